#!/usr/bin/env python3
"""Plots the files that `prescient-eval --predictions DIR` writes, one figure per trial.

* table1 (DIR/<task>/<demo>.<cut>.csv): each signal over time, the demonstration and the
  prediction of the rest made at each cut (recognition = 1 s, quarter, half), with the cuts
  marked.
* table2 (DIR/<task>/<demo>.csv): each signal over time, the operator's current sample, the
  newest received one (the delayed command) and the predictor's reference, with the ticks where
  the reference used the prediction shaded.

Writes DIR/<task>/<demo>.png beside the CSV files (at most the first 6 signals of a trial).
TASK limits the plots to one task.

Usage: /usr/bin/python3 scripts/plot_predictions.py DIR [TASK]   (needs python3-matplotlib)
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CUTS = ("recognition", "quarter", "half")
MAX_SIGNALS = 6


def read(path):
    """The header and the columns of a CSV file of numbers."""
    with open(path) as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        raise ValueError("%s: no data rows" % path)
    header = rows[0]
    columns = {name: [] for name in header}
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError("%s:%d: %d cells, expected %d" % (path, line, len(row), len(header)))
        for name, cell in zip(header, row):
            columns[name].append(float(cell))
    return header, columns


def signals_of(header, suffixes):
    """The signal names of a header `t,<s>...,<s><suffix>...`."""
    names = [h for h in header[1:] if not any(h.endswith(x) for x in suffixes) and h != "predicting"]
    return names[:MAX_SIGNALS], len(names)


def plot_table1(folder, stem, cut_files):
    files = {cut: read(os.path.join(folder, name)) for cut, name in cut_files.items()}
    header, _ = next(iter(files.values()))
    names, total = signals_of(header, ("_predicted",))
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names)), sharex=True, squeeze=False)
    # The longest file (the earliest cut) holds the most of the demonstration.
    longest = max(files.values(), key=lambda f: len(f[1]["t"]))[1]
    for ax, n in zip(axes[:, 0], names):
        ax.plot(longest["t"], longest[n], color="black", lw=1.5, label="demonstration")
        for cut in CUTS:
            if cut not in files:
                continue
            c = files[cut][1]
            line, = ax.plot(c["t"], c[n + "_predicted"], lw=1, label="predicted after the %s cut" % cut)
            ax.axvline(c["t"][0], color=line.get_color(), lw=0.6, ls=":")
        ax.set_ylabel(n)
    axes[0, 0].set_title("%s / %s%s" % (os.path.basename(folder), stem, "" if total <= MAX_SIGNALS else " (first %d of %d signals)" % (MAX_SIGNALS, total)))
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("t (s since the demonstration's start)")
    return fig


def plot_table2(folder, stem, name):
    header, c = read(os.path.join(folder, name))
    names, total = signals_of(header, ("_received", "_reference"))
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names)), sharex=True, squeeze=False)
    t = c["t"]
    for ax, n in zip(axes[:, 0], names):
        ax.plot(t, c[n], color="black", lw=1.5, label="operator (now)")
        ax.plot(t, c[n + "_received"], color="tab:gray", lw=1, label="newest received (delayed)")
        ax.plot(t, c[n + "_reference"], color="tab:red", lw=1, label="reference (compensated)")
        low, high = ax.get_ylim()
        ax.fill_between(t, low, high, where=[p > 0.5 for p in c["predicting"]], color="tab:red", alpha=0.07, lw=0,
                        label="predicting")
        ax.set_ylim(low, high)
        ax.set_ylabel(n)
    axes[0, 0].set_title("%s / %s%s" % (os.path.basename(folder), stem, "" if total <= MAX_SIGNALS else " (first %d of %d signals)" % (MAX_SIGNALS, total)))
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("t (s since the stream started)")
    return fig


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    root = sys.argv[1]
    if not os.path.isdir(root):
        sys.exit("plot_predictions.py: %s is not a folder" % root)
    tasks = sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)))
    if len(sys.argv) == 3:
        if sys.argv[2] not in tasks:
            sys.exit("plot_predictions.py: no task '%s' in %s" % (sys.argv[2], root))
        tasks = [sys.argv[2]]
    written = 0
    for task in tasks:
        folder = os.path.join(root, task)
        trials = {}  # stem -> {cut: file} (table1) or file name (table2)
        for name in sorted(os.listdir(folder)):
            if not name.endswith(".csv"):
                continue
            base = name[:-4]
            stem, _, cut = base.rpartition(".")
            if stem and cut in CUTS:
                trials.setdefault(stem, {})[cut] = name
            else:
                trials[base] = name
        for stem, files in trials.items():
            try:
                fig = plot_table1(folder, stem, files) if isinstance(files, dict) else plot_table2(folder, stem, files)
            except (OSError, ValueError, KeyError) as e:
                sys.exit("plot_predictions.py: %s/%s: %s" % (task, stem, e))
            out = os.path.join(folder, stem + ".png")
            fig.tight_layout()
            fig.savefig(out, dpi=90)
            plt.close(fig)
            written += 1
    if written == 0:
        sys.exit("plot_predictions.py: no prescient-eval --predictions files in %s" % root)
    print("plot_predictions.py: wrote %d figures under %s" % (written, root))


if __name__ == "__main__":
    main()
