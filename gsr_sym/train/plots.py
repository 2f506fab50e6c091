"""Training curves from a run folder's ``log.jsonl``: SFT loss, GRPO reward components."""

from __future__ import annotations

import json
from pathlib import Path


def _rows(folder: Path) -> list[dict]:
    """The log's rows, one per step and kind (a resumed run logs the steps after its checkpoint again:
    the last line of a step wins)."""
    rows = [json.loads(x) for x in (folder / "log.jsonl").read_text(encoding="utf-8").splitlines() if x.strip()]
    last: dict[tuple, dict] = {}
    for r in rows:
        last[(r["step"], "train_loss" in r)] = r
    return [last[k] for k in sorted(last)]


def _smooth(ys: list[float], k: int) -> list[float]:
    out = []
    for i in range(len(ys)):
        w = ys[max(0, i - k + 1):i + 1]
        out.append(sum(w) / len(w))
    return out


def plot_sft(folder: str | Path, path: str | Path) -> None:
    """Loss and answer-token accuracy per logged step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in _rows(Path(folder)) if "loss" in r and "train_loss" not in r]
    steps = [r["step"] for r in rows]
    fig, ax = plt.subplots(figsize=(6.4, 3.0), dpi=120)
    ax.plot(steps, [r["loss"] for r in rows], label="loss (answer tokens)")
    ax.set_xlabel("optimizer step")
    ax.set_ylabel("loss")
    ax.set_yscale("log")
    ax2 = ax.twinx()
    ax2.plot(steps, [r.get("mean_token_accuracy", 0) for r in rows], color="tab:orange", label="token accuracy")
    ax2.set_ylabel("token accuracy")
    ax2.set_ylim(0, 1)
    fig.legend(loc="upper center", ncol=2, fontsize=8, frameon=False)
    ax.set_title("SFT", fontsize=9, loc="left")
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def plot_grpo(folder: str | Path, path: str | Path, *, window: int = 10) -> None:
    """Every reward component's batch mean per step (moving average over ``window`` steps)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in _rows(Path(folder)) if "reward" in r]
    steps = [r["step"] for r in rows]
    keys = sorted({k for r in rows for k in r if k.startswith("rewards/") and k.endswith("/mean")})
    fig, ax = plt.subplots(figsize=(6.4, 3.0), dpi=120)
    for k in keys:
        ax.plot(steps, _smooth([r[k] for r in rows], window), label=k.split("/")[1])
    ax.plot(steps, _smooth([r["reward"] for r in rows], window), color="black", lw=2, label="weighted total")
    ax.set_xlabel("GRPO step")
    ax.set_ylabel(f"batch mean (moving average, {window})")
    ax.legend(fontsize=7, ncol=3, frameon=False)
    ax.set_title("GRPO reward components", fontsize=9, loc="left")
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
