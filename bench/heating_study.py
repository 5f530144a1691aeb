"""The heating study (README, "Heating"): what only voltarm's motor bank can show.

Runs ``configs/scara_heating.yaml`` (Simulation 1's circle for 30 laps with a 1.5 kg payload
the controller does not know, the motors heating) twice: with the paper's adaptive controller
and without adaptation (``controller.alpha = 0``, the baseline that does not adapt). Prints the
temperature, resistance and tracking error lap by lap, and draws the figure: winding
temperature, ``R(T) / R`` and the RMS tracking error of each lap, over time.

    python bench/heating_study.py [--out docs/heating.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from voltarm.analysis.metrics import error_norm, summary
from voltarm.config import load_config
from voltarm.experiment import Experiment

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "scara_heating.yaml"
CASES = {"adaptive (paper, alpha = 0.285)": [], "no adaptation (alpha = 0)": ["controller.alpha=0"]}
LAP = 6.0  # [s], the circle's period


def run(overrides: list[str]) -> dict[str, np.ndarray]:
    """One run: time, winding temperatures, R(T)/R and the RMS error of each lap."""
    exp = Experiment.build(load_config(CONFIG, overrides))
    res = exp.run()
    thermal = exp.arm.electric.thermal
    assert thermal is not None
    temp = np.asarray(res["temperature"])
    ratio = 1.0 + thermal.tempcoef * (temp - thermal.reftemp)
    err = error_norm(res)
    per_lap = round(LAP / res.record_period)
    laps = len(err) // per_lap
    lap_rms = np.sqrt(np.mean(err[: laps * per_lap].reshape(laps, per_lap) ** 2, axis=1))
    return {"t": np.asarray(res.t), "temperature": temp, "ratio": ratio,
            "lap_t": (np.arange(laps) + 1) * LAP, "lap_rms": lap_rms,
            "summary": np.array([summary(res)["winding_temperature_max_c"]])}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "heating.png")
    args = parser.parse_args()
    runs = {label: run(overrides) for label, overrides in CASES.items()}
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.0), sharex=True)
    for (label, r), style in zip(runs.items(), ("-", "--"), strict=True):
        for j, color in zip(range(3), ("C0", "C1", "C2"), strict=True):
            name = f"joint{j + 1}"
            axes[0].plot(r["t"], r["temperature"][:, j], style, color=color,
                         label=f"{name}, {label}" if j == 2 or style == "-" else None)  # fmt: skip
        axes[1].plot(r["t"], r["ratio"][:, 2], style, color="C2", label=f"joint3, {label}")
        axes[2].semilogy(r["lap_t"], 1e3 * r["lap_rms"], style + "o", ms=3, label=label)
    axes[0].set_ylabel("winding temperature [°C]")
    axes[1].set_ylabel("R(T) / R")
    axes[2].set_ylabel("RMS task error of the lap [mm]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("SCARA, 1.5 kg unknown payload, 30 laps: the quill's winding heats")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"figure: {args.out}")
    print(f"{'controller':<34}{'T3 max [°C]':>12}{'R3/R end':>10}{'lap 2 [mm]':>12}"
          f"{'lap 30 [mm]':>12}{'ratio':>8}")  # fmt: skip
    for label, r in runs.items():
        first, last = 1e3 * r["lap_rms"][1], 1e3 * r["lap_rms"][-1]  # lap 1 has the start
        print(f"{label:<34}{r['temperature'][:, 2].max():12.1f}{r['ratio'][-1, 2]:10.3f}"
              f"{first:12.4f}{last:12.4f}{last / first:8.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
