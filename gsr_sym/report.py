"""Human-readable verification reports (the default output of ``gsr-sym verify``)."""

from __future__ import annotations

import os
import sys

from gsr_sym.errors import shown
from gsr_sym.verify import PlanReport, StepReport

_COLORS = {"ok": "32", "bad": "31", "warn": "33", "dim": "2", "bold": "1"}


def use_color(stream=None) -> bool:
    """Colour only on a terminal and never when ``NO_COLOR`` is set."""
    stream = stream or sys.stdout
    return not os.environ.get("NO_COLOR") and hasattr(stream, "isatty") and stream.isatty()


def _paint(text: str, style: str, color: bool) -> str:
    return f"\x1b[{_COLORS[style]}m{text}\x1b[0m" if color else text


def _verdict(s: StepReport) -> tuple[str, str]:
    if not s.checked:
        return (s.error.value if s.error else "skipped"), "dim"
    if s.valid:
        return ("ok" if s.error is None else s.error.value), ("ok" if s.error is None else "warn")
    return (s.error.value if s.error else "invalid"), "bad"


def _clip(text: str, width: int) -> str:
    text = " ".join(shown(text[: width * 4], width * 4).split())  # escaped: a plan's text is not trusted
    return text if len(text) <= width else text[: width - 1] + "…"


def format_report(report: PlanReport, *, name: str | None = None, color: bool = False) -> str:
    """A step table: command, verdict, ΔSG or the reasons it failed, and task progress."""
    p = report.problem
    lines = []
    title = shown(name or p.name, 200)
    lines.append(_paint(title, "bold", color) + (f" — {shown(p.instruction, 400)}" if p.instruction else ""))
    if p.goal_formula is not None:
        lines.append(f"goal: {shown(p.goal_formula.text, 2000)}")
    lines.append(f"{'#':>3}  {'step':<36} {'verdict':<15} {'progress':>8}  ΔSG / why")
    for s in report.steps:
        verdict, style = _verdict(s)
        step = s.command or _clip(s.text, 36)
        detail = str(s.delta) if s.valid and s.error is None and s.command != "END" else s.message
        if s.command == "END" and s.valid:
            detail = "the goal holds"
        lines.append(f"{s.index:>3}  {_clip(step, 36):<36} {_paint(f'{verdict:<15}', style, color)} "
                     f"{s.progress:>8.2f}  {shown(detail, 600)}")
        for u in s.unmet:
            lines.append(f"{'':>5}{_paint('unmet', 'dim', color)} {u.atom}: {u.sentence} [{u.kind.value}]")
        if s.suggestion and f"'{s.suggestion}'" not in s.message:
            lines.append(f"{'':>5}{_paint('hint', 'dim', color)} did you mean '{s.suggestion}'?")
    verdict = "VALID" if report.valid else f"INVALID (first failure at step {report.first_failure})"
    goal = {True: "goal satisfied", False: "goal not satisfied", None: "no goal"}[report.goal_satisfied]
    style = "ok" if report.success else "bad"
    lines.append(_paint(f"result: {verdict} · {goal} · progress {report.progress:.2f}", style, color))
    return "\n".join(lines)
