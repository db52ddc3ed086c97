#!/usr/bin/env python3
"""Plots the traces written by icub_prescient (like the paper's Fig. 6): for one trial, what the
operator commands, the reference the robot executed, and what the operator sees (the robot's
state sent back with the backward delay), with and without compensation.

Usage: /usr/bin/python3 scripts/plot_icub.py OUT_DIR [TRIAL]   (needs python3-matplotlib)
Writes OUT_DIR/trialN.png.
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], [[float(x) for x in r] for r in rows[1:]]
    return {h: [r[i] for r in data] for i, h in enumerate(head)}


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "icub_prescient_out"
    trial = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    comp = load(os.path.join(out, "trial%d_compensated.csv" % trial))
    dela = load(os.path.join(out, "trial%d_delayed.csv" % trial))
    signals = [("r_hand_x", "r. hand x [cm]", 100), ("r_hand_y", "r. hand y [cm]", 100),
               ("r_hand_z", "r. hand z [cm]", 100), ("com_x", "CoM x [cm]", 100),
               ("waist_z", "waist z [cm]", 100), ("torso_pitch", "torso pitch [rad]", 1)]
    fig, axes = plt.subplots(len(signals), 1, figsize=(8, 2.0 * len(signals)), sharex=True)
    for ax, (name, label, scale) in zip(axes, signals):
        t = comp["t"]
        ax.plot(t, [scale * v for v in comp["command_" + name]], "k-", lw=2, label="operator now")
        ax.plot(t, [scale * v for v in dela["operator_view_" + name]], "r--", label="seen, no compensation")
        ax.plot(t, [scale * v for v in comp["operator_view_" + name]], "g-", label="seen, prescient")
        ax.plot(t, [scale * v for v in comp["robot_reference_" + name]], "b:", label="robot reference (prescient)")
        ax.set_ylabel(label)
    axes[0].legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    path = os.path.join(out, "trial%d.png" % trial)
    fig.savefig(path, dpi=120)
    print(path)


if __name__ == "__main__":
    main()
