#!/usr/bin/env python3
"""Plots the traces written by icub_prescient for one trial:
- OUT_DIR/trialN.png: what the operator commands, the reference the robot executed, and what the
  operator sees (the robot's state sent back with the backward delay), with and without
  compensation;
- OUT_DIR/trialN_table2.png: the paper's Table 2 protocol, like its Fig. 6: the operator's
  command now against the controller's reference, delayed or forward-compensated (Eq. 17).
Where the trace has the predictor's mode, the time it blends its prediction in is shaded light
green, the time it predicts darker.

Usage: /usr/bin/python3 scripts/plot_icub.py OUT_DIR [TRIAL]   (needs python3-matplotlib)
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    """Columns by name: numbers as floats, the predictor's mode as its name."""
    with open(path) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], rows[1:]
    return {h: [r[i] if h == "predictor_mode" else float(r[i]) for r in data] for i, h in enumerate(head)}


def shade_modes(ax, trace):
    """Shades where the predictor blends its prediction in (light) and predicts (darker)."""
    modes = trace.get("predictor_mode")
    if not modes:
        return
    t = trace["t"]
    for mode, alpha in (("blending_in", 0.08), ("predicting", 0.16)):
        start = None
        for i, m in enumerate(modes + ["end"]):
            if m == mode and start is None:
                start = i
            elif m != mode and start is not None:
                ax.axvspan(t[start], t[min(i, len(t) - 1)], color="tab:green", alpha=alpha, lw=0)
                start = None


SIGNALS = [("r_hand_x", "r. hand x [cm]", 100), ("r_hand_y", "r. hand y [cm]", 100),
           ("r_hand_z", "r. hand z [cm]", 100), ("com_x", "CoM x [cm]", 100),
           ("waist_z", "waist z [cm]", 100), ("torso_pitch", "torso pitch [rad]", 1)]


def figure(path, t, lines, modes=None):
    """lines: (trace, column prefix, style, label) drawn for every signal; modes: the trace whose
    predictor modes are shaded."""
    fig, axes = plt.subplots(len(SIGNALS), 1, figsize=(8, 2.0 * len(SIGNALS)), sharex=True)
    for ax, (name, label, scale) in zip(axes, SIGNALS):
        if modes is not None:
            shade_modes(ax, modes)
        for trace, prefix, style, legend in lines:
            ax.plot(t, [scale * v for v in trace[prefix + name]], style, lw=2 if style == "k-" else 1, label=legend)
        ax.set_ylabel(label)
    axes[0].legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(path)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "icub_prescient_out"
    trial = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    comp = load(os.path.join(out, "trial%d_compensated.csv" % trial))
    dela = load(os.path.join(out, "trial%d_delayed.csv" % trial))
    figure(os.path.join(out, "trial%d.png" % trial), comp["t"], [
        (comp, "command_", "k-", "operator now"),
        (dela, "operator_view_", "r--", "seen, no compensation"),
        (comp, "operator_view_", "g-", "seen, prescient"),
        (comp, "robot_reference_", "b:", "robot reference (prescient)")], modes=comp)
    forward_path = os.path.join(out, "trial%d_forward.csv" % trial)
    if os.path.exists(forward_path):
        fwd = load(forward_path)
        figure(os.path.join(out, "trial%d_table2.png" % trial), fwd["t"], [
            (fwd, "command_", "k-", "operator now"),
            (dela, "robot_reference_", "r--", "robot reference, delayed"),
            (fwd, "robot_reference_", "g-", "robot reference, forward-compensated")], modes=fwd)


if __name__ == "__main__":
    main()
