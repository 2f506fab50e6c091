"""Augmentation: consistent object-name replacement, goal rephrasing, render seeds,
end-state variants and the text descriptions of scene grounding.

Name replacement keeps every node's ``category`` (a category the taxonomy knows, so the
renamed scene compiles) and renames the *words*: node ids (``red_cube_1`` ->
``red_block_1``), the instruction ("cubes" -> "blocks") and therefore every label that
names an object.  The verifier then recomputes each label in the renamed world.
"""

from __future__ import annotations

import hashlib
import random
import re
from collections.abc import Mapping, Sequence
from dataclasses import replace

from gsr_sym.scene_graph import Edge, Node, SceneGraph, scene_graph

#: id token -> synonyms (one is drawn per scene for the renamed variant).
SYNONYMS: dict[str, tuple[str, ...]] = {
    "cube": ("block", "brick"),
    "mug": ("cup",),
    "box": ("bin", "crate"),
    "table": ("desk",),
    "cabinet": ("cupboard", "dresser"),
    "plate": ("dish",),
    "bowl": ("basin",),
    "tray": ("platter",),
    "pan": ("skillet",),
    "book": ("notebook",),
    "vase": ("jar",),
    "ketchup": ("catsup",),
    "cookies": ("biscuits",),
    "corn": ("maize",),
    "floor": ("ground",),
}
#: singular -> plural, for rewriting instructions.
_PLURALS = {"cube": "cubes", "block": "blocks", "brick": "bricks", "mug": "mugs", "cup": "cups", "box": "boxes",
            "bin": "bins", "crate": "crates", "table": "tables", "desk": "desks", "cabinet": "cabinets",
            "cupboard": "cupboards", "dresser": "dressers", "plate": "plates", "dish": "dishes", "bowl": "bowls",
            "basin": "basins", "book": "books", "notebook": "notebooks"}

#: How many variants each augmentation gives (the paper's table).
SHUFFLES = 3
NAMINGS = 2
PHRASINGS = 2
END_STATES = ("graph", "delta", "edges", "sentences")
GROUNDING_TEMPLATES = 3


def stable_int(*parts: object) -> int:
    """A deterministic 32-bit number of ``parts`` (Python's ``hash`` of str is salted)."""
    h = hashlib.blake2b("\x1f".join(map(str, parts)).encode(), digest_size=4).digest()
    return int.from_bytes(h, "big")


def rename_map(graph: SceneGraph, rng: random.Random) -> dict[str, str]:
    """id -> new id, replacing each known token with one synonym drawn for this scene."""
    tokens = sorted({t for n in graph.nodes for t in n.id.split("_")} & set(SYNONYMS))
    pick = {t: rng.choice(SYNONYMS[t]) for t in tokens}
    out = {n.id: "_".join(pick.get(t, t) for t in n.id.split("_")) for n in graph.nodes}
    if len(set(out.values())) != len(out):  # cannot happen with the table above; stay safe
        return {k: k for k in out}
    return out


def word_map(mapping: Mapping[str, str]) -> dict[str, str]:
    """Token -> synonym as used by ``mapping`` (for the instruction text)."""
    words: dict[str, str] = {}
    for old, new in mapping.items():
        for a, b in zip(old.split("_"), new.split("_")):
            if a != b:
                words[a] = b
    return words


def rename_graph(graph: SceneGraph, mapping: Mapping[str, str]) -> SceneGraph:
    nodes = [replace(n, id=mapping[n.id], parts=tuple(mapping[p] for p in n.parts)) for n in graph.nodes]
    edges = [Edge(mapping[e.source], e.relation, mapping[e.target]) for e in graph.edges]
    held = mapping[graph.holding] if graph.holding else None
    return scene_graph(nodes, edges, held)


def rename_text(text: str, words: Mapping[str, str]) -> str:
    """Rewrite the words of an instruction (plurals too), keeping capitals."""
    table = dict(words)
    for a, b in words.items():
        if a in _PLURALS and b in _PLURALS:
            table[_PLURALS[a]] = _PLURALS[b]
    if not table:
        return text
    pat = re.compile(r"\b(" + "|".join(sorted(map(re.escape, table), key=len, reverse=True)) + r")\b", re.IGNORECASE)

    def sub(m: re.Match) -> str:
        w = m.group(0)
        new = table[w.lower()]
        return new.capitalize() if w[0].isupper() else new

    return pat.sub(sub, text)


def rename_ids(text: str, mapping: Mapping[str, str]) -> str:
    """Replace whole node ids in a command or a goal formula."""
    if not mapping:
        return text
    return re.sub(r"(?<!- )(?<![?\w-])[A-Za-z][A-Za-z0-9_\-]*", lambda m: mapping.get(m.group(0), m.group(0)), text)


def phrasings(instruction: str, paraphrases: Sequence[str], scene_key: str) -> tuple[str, ...]:
    """The original instruction and one paraphrase (drawn per scene)."""
    if not paraphrases:
        return (instruction,)
    return (instruction, paraphrases[stable_int("phrase", scene_key) % len(paraphrases)])


def strip(graph: SceneGraph) -> SceneGraph:
    """The symbolic graph: no poses, boxes, keypoints, asset names or meta (what prompts and labels use)."""
    nodes = []
    for n in graph.nodes:
        attrs = {k: v for k, v in n.attributes.items() if k != "asset"}
        nodes.append(Node(n.id, n.category, attrs, n.states, n.parts))
    return scene_graph(nodes, graph.edges, graph.holding)


# -- scene descriptions (scene grounding) ------------------------------------------------

_REL = (
    {"ontop": "{s} is on top of {t}", "inside": "{s} is inside {t}", "beside": "{s} is beside {t}"},
    {"ontop": "{s} rests on {t}", "inside": "{s} sits in {t}", "beside": "{s} stands next to {t}"},
    {"ontop": "you can find {s} on {t}", "inside": "{t} contains {s}", "beside": "{s} and {t} are side by side"},
)
_OBJ = (
    "{id} is a {desc}",
    "there is a {desc} called {id}",
    "the scene has {id}, a {desc}",
)
_PARTS = ("{id} has the parts {parts}", "{id} is made of {parts}", "the parts of {id} are {parts}")
_HOLD = ("the robot holds {x}", "the gripper is holding {x}", "{x} is in the robot's gripper")
_EMPTY = ("the robot's hand is empty", "the gripper holds nothing", "nothing is in the robot's gripper")


def _desc(n: Node) -> str:
    bits = []
    for k in sorted(n.attributes):
        if k == "asset":
            continue
        v = n.attributes[k]
        if isinstance(v, (str, int, float)) and not isinstance(v, bool):
            bits.append(str(v) if k == "color" else f"{k}={v}")
    word = " ".join([*bits, n.category])
    if n.states:
        word += " that is " + " and ".join(sorted(n.states))
    return word


def describe(graph: SceneGraph, template: int, seed: int) -> str:
    """A text description of ``graph`` in one of three phrasings; sentence order from ``seed``."""
    k = template % GROUNDING_TEMPLATES
    sentences = [_OBJ[k].format(id=n.id, desc=_desc(n)) for n in graph.nodes]
    sentences += [_PARTS[k].format(id=n.id, parts=", ".join(n.parts)) for n in graph.nodes if n.parts]
    sentences += [_REL[k][e.relation].format(s=e.source, t=e.target) for e in graph.edges]
    random.Random(seed).shuffle(sentences)
    sentences.append(_HOLD[k].format(x=graph.holding) if graph.holding else _EMPTY[k])
    return " ".join(s + "." for s in sentences)


def edge_sentence(e: Edge) -> str:
    return _REL[0][e.relation].format(s=e.source, t=e.target)
