#!/usr/bin/env python3
"""Boxplots of the whole-body controller's tracking error per task, from the tracking_error.csv
that icub_prescient writes (one row per training demonstration executed without delay; each value
is the RMS over that demonstration of the task's error norm): the kind of figure of the paper's
supplementary "teleoperation controller tracking error".

Writes OUT_DIR/tracking_error.png: Cartesian tasks in cm on the left, postural tasks in rad on
the right.

Usage: /usr/bin/python3 scripts/plot_tracking.py OUT_DIR   (needs python3-matplotlib)
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CARTESIAN = [("com_cm", "CoM x/y"), ("right_hand_cm", "right hand"), ("left_hand_cm", "left hand"),
             ("waist_cm", "waist z")]
POSTURAL = [("head_rad", "head"), ("torso_rad", "torso"), ("arms_rad", "elbows, wrists")]


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    path = os.path.join(out, "tracking_error.csv")
    try:
        with open(path) as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit("plot_tracking.py: %s" % e)
    if not rows:
        sys.exit("plot_tracking.py: %s has no demonstrations" % path)
    try:
        column = {k: [float(r[k]) for r in rows] for k, _ in CARTESIAN + POSTURAL}
    except (KeyError, ValueError) as e:
        sys.exit("plot_tracking.py: %s: bad or missing column (%s)" % (path, e))
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for ax, group, unit in ((left, CARTESIAN, "cm"), (right, POSTURAL, "rad")):
        ax.boxplot([column[k] for k, _ in group])
        ax.set_xticks(range(1, len(group) + 1))
        ax.set_xticklabels([label for _, label in group])
        ax.set_ylabel("RMS tracking error [%s]" % unit)
    fig.suptitle("controller tracking error over %d training demonstrations (no delay)" % len(rows))
    fig.tight_layout()
    target = os.path.join(out, "tracking_error.png")
    fig.savefig(target, dpi=120)
    print(target)


if __name__ == "__main__":
    main()
