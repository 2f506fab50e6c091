"""Headless frames of a world: pybullet's TinyRenderer (no display, no GPU) to PNG and GIF."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gsr_sym.sim.world import World

WIDTH, HEIGHT = 320, 240


def frame(world: World, *, width: int = WIDTH, height: int = HEIGHT) -> Any:
    """A PIL image of the scene, seen from above the robot's side (-y), turned so the fronts show."""
    from PIL import Image

    p = world.p
    lo, hi = [1e9] * 3, [-1e9] * 3
    for nid, b in world.bodies.items():
        if world.kinds[nid] == "floor":
            continue
        a, c = world.aabb(nid)
        lo = [min(x, y) for x, y in zip(lo, a)]
        hi = [max(x, y) for x, y in zip(hi, c)]
    if lo[0] > hi[0]:
        lo, hi = [-0.5, -0.5, 0.0], [0.5, 0.5, 1.0]
    centre = [(a + b) / 2 for a, b in zip(lo, hi)]
    centre[2] = max(centre[2], 0.5)
    extent = max(hi[0] - lo[0], hi[1] - lo[1], 1.0)
    view = p.computeViewMatrixFromYawPitchRoll(centre, 0.8 * extent + 0.6, -30, -55, 0, 2)
    proj = p.computeProjectionMatrixFOV(60, width / height, 0.05, 10.0)
    _, _, rgba, _, _ = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                                        shadow=0, lightDirection=[0.4, -0.6, 1.0])
    img = Image.frombytes("RGBA", (width, height), bytes(bytearray(_flat(rgba))))
    return img.convert("RGB")


def _flat(rgba: Any) -> Any:
    try:  # numpy array (pybullet built with numpy) or a flat list
        import numpy as np

        return np.asarray(rgba, dtype=np.uint8).reshape(-1).tobytes()
    except ImportError:  # pragma: no cover
        return bytes(int(v) for v in rgba)


def save_gif(frames: Sequence[Any], path: str | Path, *, ms: int = 600) -> None:
    """An animated GIF of ``frames`` (PIL images), each shown ``ms`` milliseconds, looping."""
    if not frames:
        return
    first, *rest = frames
    first.save(path, save_all=True, append_images=list(rest), duration=ms, loop=0, optimize=True)
