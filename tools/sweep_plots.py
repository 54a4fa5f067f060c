#!/usr/bin/python3
"""Plot a ptsim sweep file (the HDF5 file of `ptsim sweep`; layout in engine/io/sweep_file.hpp).

    /usr/bin/python3 tools/sweep_plots.py IN.h5 [-o DIR] [--pdf]

Also used by tools/ptsim_plot.py, which hands a sweep file to plot_sweep(). Figures, in DIR
(default: the directory of IN), <stem> = the file name of IN without its extension:

* <stem>_settling_histograms.png: the settling-time histogram of every cell (/cells/statistics
  histogram on histogram_edges), annotated with the sample size (settled runs with a finite
  settling time), the median and the not-settled and failed counts; the prescribed time T is a
  dotted line. Up to 16 cells: one panel per cell. More cells (the 32-cell robustness study): one
  panel per combination of the other axes, the controllers side by side in every bin (their own
  colour; the annotation goes into the legend), provided another axis varies and the grouping
  axis (the controller, else the fastest-varying axis) has at most 8 values; otherwise one panel
  per cell. More than 16 panels: further pages <stem>_settling_histograms_2.png, _3, ...
* <stem>_settling_ecdf.png: the empirical distribution function of the settling times of each
  cell, from the /runs table. The y-axis is the fraction of the cell's runs (rows present) that
  settled by t, so a curve ends at settled / runs: the gap to 1 is the not settled and failed
  runs. Up to 8 cells in one panel; more: panels grouped as the histograms, or (nothing to group
  by) 8 consecutive cells per panel; pages as for the histograms.
* <stem>_deviation_histograms.png: the settling-time accuracy |t_s - T|/T of every cell on a log
  scale (/cells/statistics deviation_histogram on deviation_histogram_edges, two bins per decade
  from 1e-16 to 1), one panel per cell (pages of 16 as above), annotated with the median and the
  max of |t_s - T|/T, the runs below 1e-16 (t_s = T to the precision of t_s) and above 1, and,
  when the sweep ran with integrator.error_estimate, the median estimate / T and the runs whose
  estimate is >= |t_s - T|. Not written (a note on stderr) for a file without these statistics
  (written before them, or an interrupted sweep without /cells/statistics).
* <stem>_residual_vs_noise.png: the final residual (the median, and the 5-95 % band, of
  final_residual over the settled and not settled runs: /cells/statistics
  final_residual_quantiles) against the noise amplitude, one line per controller, one panel per
  disturbance amplitude. Log-log axes; the noise amplitude 0 is drawn one decade left of the
  smallest positive amplitude, past a broken-axis mark, with the tick labelled "0" and a hollow
  marker joined by a dotted segment; residuals exactly 0 are drawn on a floor line one decade
  below the smallest positive value (grey), as tools/ptsim_plot.py does. Not written (a note on
  stderr) when the sweep has no noise_amplitude axis.
* <stem>_failures.png: per cell, a horizontal stacked bar of the settled, not settled and failed
  (solver_failure + event_limit) counts, plus the runs missing from an interrupted sweep.

Panel titles and legends name the cell by the values of the axes that vary (/cells attribute
`axes` with axis_sizes > 1); figure titles name the scenario (the `name:` line of /scenario's yaml
attribute, else the file stem). With --pdf every figure is also written as a PDF. Each written file
is printed on its own line.

An interrupted sweep may have no /cells/statistics: the counts, histograms and quantiles are then
computed from /runs with the definitions of engine/sweep/statistics.hpp (tools/ptsim_files.py:
histogram on [0, horizon] with the scenario's histogram_bins, else the engine's default 50,
numpy's default "linear" quantiles), and every figure says so. Apart from that the script only
reads and counts: no dynamics in Python.

Exit codes (those of ptsim): 0 success, 1 failure while plotting, 2 bad input (missing,
unreadable, not a sweep file).
"""

import argparse
import math
import os
import sys

sys.dont_write_bytecode = True  # keep tools/ free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ptsim_files as pf  # noqa: E402  (the sweep-file reader, format checks, style)

MAX_PANELS = 16           # panels per figure (histograms, ECDF)
MAX_CELLS_ONE_PANEL = 16  # histograms: one panel per cell up to this many cells
MAX_ECDF_LINES = 8        # ECDF: a single panel up to this many cells (and lines per panel)
MAX_GROUP_LINES = 8       # cells grouped into panels by an axis of at most this many values
COUNT_COLOURS = {"settled": "tab:green", "not settled": "tab:orange", "failed": "tab:red",
                 "missing": "0.85"}

# The /cells datasets of the grid axes (engine/sweep/grid.hpp order) and their short labels.
AXIS_LABELS = {
    "controller": "",
    "T": "T",
    "sampling_scheme": "scheme",
    "sampling_period": "h",
    "tau": "tau",
    "disturbance_amplitude": "dist",
    "disturbance_frequency": "dist freq",
    "noise_amplitude": "noise",
    "rtol": "rtol",
    "atol": "atol",
    "method": "method",
    "arrival_threshold": "eps_a",
}


# --------------------------------------------------------------------------------------------
# Labels, layout and helpers
# --------------------------------------------------------------------------------------------


def _fmt_value(axis, v):
    if axis in pf.STRING_AXES:
        return str(v)
    v = float(v)
    if not math.isfinite(v):
        return "none"
    return f"{v:g}"


def cell_label(data, c, axes=None):
    """"ct, dist 1, noise 0.001": the cell's values along `axes` (default: the varying axes)."""
    axes = data["varying"] if axes is None else axes
    if not axes:
        return "all runs" if data["cells"] == 1 else f"cell {c}"
    parts = []
    for a in axes:
        value = _fmt_value(a, data["values"][a][c])
        parts.append(f"{AXIS_LABELS.get(a, a)} {value}".strip())
    return ", ".join(parts)


def _quantile_index(data, q):
    levels = data["quantile_levels"]
    for k, level in enumerate(levels):
        if abs(level - q) < 1e-12:
            return k
    return None


def median_settling_time(data, c):
    k = _quantile_index(data, 0.5)
    if k is not None and int(data["stats"]["count"][c]) > 0:
        return float(data["stats"]["quantiles"][c][k])
    import numpy as np
    t = _settled_times(data, c)
    return float(np.median(t)) if len(t) else float("nan")


def _settled_times(data, c):
    import numpy as np
    runs = data["runs"]
    m = (runs["cell"] == c) & (runs["status"] == data["status"]["settled"]) & np.isfinite(
        runs["settling_time"])
    return np.sort(runs["settling_time"][m])


def _cell_T(data, c):
    T = data["values"].get("T")
    return float(T[c]) if T is not None and math.isfinite(float(T[c])) else None


def line_axis(data):
    """The axis drawn as lines (or side-by-side bars) inside a panel when cells are grouped:
    the controller if it varies, else the fastest-varying axis."""
    if "controller" in data["varying"]:
        return "controller"
    return data["varying"][-1] if data["varying"] else None


def can_group(data):
    """Whether cells can share panels by line_axis(): it exists, another axis varies, and it has
    at most MAX_GROUP_LINES values (distinguishable colours)."""
    la = line_axis(data)
    if la is None or len(data["varying"]) < 2:
        return False
    return len({_fmt_value(la, v) for v in data["values"][la]}) <= MAX_GROUP_LINES


def grouped_panels(data):
    """[(title, [cells])]: one panel per combination of the varying axes other than
    line_axis(), in cell order."""
    la = line_axis(data)
    others = [a for a in data["varying"] if a != la]
    panels, index = [], {}
    for c in range(data["cells"]):
        key = tuple(_fmt_value(a, data["values"][a][c]) for a in others)
        if key not in index:
            index[key] = len(panels)
            title = cell_label(data, c, others) if others else "all cells"
            panels.append((title, []))
        panels[index[key]][1].append(c)
    return panels


def _pages(items, per_page):
    return [items[k:k + per_page] for k in range(0, len(items), per_page)] or [[]]


def _grid(n):
    ncols = min(4, max(1, n))
    nrows = max(1, math.ceil(n / ncols))
    return nrows, ncols


def _source_note(data):
    rows = len(data["runs"]["index"])
    total = data["total_runs"] or rows
    if data["statistics_source"] == "runs":
        note = (f"no /cells/statistics (interrupted sweep?): statistics computed from /runs, "
                f"{rows} of {total} runs")
    elif data["statistics_complete"] is False:
        note = f"incomplete sweep: statistics of {rows} of {total} runs"
    else:
        note = (f"{data['cells']} cell{'s' if data['cells'] != 1 else ''} x "
                f"{data['runs_per_cell']} runs")
    return note


def _suptitle(fig, data, what):
    fig.suptitle(f"{data['name']}: {what}\n({_source_note(data)})", fontsize=11)


def _colours(n):
    import matplotlib.pyplot as plt
    cmap = plt.get_cmap("tab10" if n <= 10 else "tab20")
    return [cmap(k % cmap.N) for k in range(n)]


def _fmt_time(t):
    return f"{t:.10g}" if math.isfinite(t) else "-"


def _page_name(base, k):
    return base if k == 0 else f"{base}_{k + 1}"


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def _annotation(data, c, short=False):
    """The histogram annotation of cell c: the sample size n (settled runs with a finite
    settling time; the settled count too if it differs), the median, not settled, failed."""
    s = data["stats"]
    count, settled = int(s["count"][c]), int(s["settled"][c])
    ns, failed, present = int(s["not_settled"][c]), int(s["failed"][c]), int(s["runs"][c])
    med = median_settling_time(data, c)
    n_text = f"n = {count}" + (f" (settled {settled})" if settled != count else "")
    if present == 0:
        return "no run in the file" if short else "no run in the file\n(sweep interrupted)"
    if short:
        return (f"{n_text}, median {_fmt_time(med)}, not settled {ns}, failed {failed}"
                if count else f"no settled run; not settled {ns}, failed {failed}")
    lines = [n_text, f"median = {_fmt_time(med)}", f"not settled = {ns}", f"failed = {failed}"]
    return "\n".join(lines)


def figures_histograms(data):
    """[(figure, name suffix)] of the settling-time histograms."""
    import matplotlib.pyplot as plt
    import numpy as np

    s = data["stats"]
    edges = np.asarray(s["histogram_edges"], dtype=float)
    hist = np.asarray(s["histogram"]).reshape(data["cells"], -1)
    C = data["cells"]
    one_per_cell = C <= MAX_CELLS_ONE_PANEL or not can_group(data)
    if one_per_cell:
        panels = [(cell_label(data, c), [c]) for c in range(C)]
    else:
        panels = grouped_panels(data)
    la = line_axis(data)
    line_values = []
    if not one_per_cell:
        for c in range(C):
            v = _fmt_value(la, data["values"][la][c])
            if v not in line_values:
                line_values.append(v)
    colours = _colours(max(1, len(line_values)))
    figures = []
    pages = _pages(panels, MAX_PANELS)
    for k, page in enumerate(pages):
        nrows, ncols = _grid(len(page))
        fig, axes = plt.subplots(nrows, ncols,
                                 figsize=(max(7.0, 4.2 * ncols), max(4.5, 3.2 * nrows + 1.0)),
                                 constrained_layout=True, squeeze=False)
        for ax in axes.flat[len(page):]:
            ax.axis("off")
        for ax, (title, members) in zip(axes.flat, page):
            widths = np.diff(edges)
            if one_per_cell:
                c = members[0]
                h = hist[c]
                if h.sum() > 0:
                    ax.bar(edges[:-1], h, width=widths, align="edge", color="tab:blue",
                           edgecolor="tab:blue", lw=0.5)
                else:
                    ax.text(0.5, 0.5, "no settled run" if int(s["runs"][c]) else "no run",
                            ha="center", va="center", transform=ax.transAxes,
                            color=pf.ZERO_COLOUR, fontsize=10)
                ax.text(0.02, 0.97, _annotation(data, c), ha="left", va="top", fontsize=7,
                        transform=ax.transAxes, family="monospace",
                        bbox=dict(facecolor="white", alpha=0.8, lw=0))
            else:
                n = len(line_values)
                for c in members:
                    j = line_values.index(_fmt_value(la, data["values"][la][c]))
                    label = (f"{_fmt_value(la, data['values'][la][c])}: "
                             f"{_annotation(data, c, short=True)}")
                    ax.bar(edges[:-1] + widths * j / n, hist[c], width=widths / n, align="edge",
                           color=colours[j], label=label)
                ax.legend(fontsize=6, loc="upper left", title=AXIS_LABELS.get(la) or la,
                          title_fontsize=6)
            T = _cell_T(data, members[0])
            if T is not None:
                ax.axvline(T, color="k", ls=":", lw=0.8)
            if len(edges) > 1:
                ax.set_xlim(edges[0], edges[-1])
            ymax = max([int(hist[c].max()) if hist[c].size else 0 for c in members] + [1])
            ax.set_ylim(0, ymax * (1.9 if not one_per_cell else 1.45))
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("settling time", fontsize=8)
            ax.set_ylabel("runs", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        what = "settling-time histograms"
        if not one_per_cell:
            what += f" (bars side by side by {la})"
        if len(pages) > 1:
            what += f", page {k + 1} of {len(pages)}"
        _suptitle(fig, data, what + "; dotted: T")
        figures.append((fig, _page_name("settling_histograms", k)))
    return figures


def figures_deviation_histograms(data):
    """[(figure, name suffix)] of the log-scale histograms of |t_s - T|/T; [] without them."""
    import matplotlib.pyplot as plt
    import numpy as np

    s = data["stats"]
    if "deviation_histogram" not in s:
        return []
    C = data["cells"]
    edges = np.asarray(s["deviation_histogram_edges"], dtype=float)
    hist = np.asarray(s["deviation_histogram"]).reshape(C, -1)
    q50 = _quantile_index(data, 0.5)
    figures = []
    pages = _pages(list(range(C)), MAX_PANELS)
    for k, page in enumerate(pages):
        nrows, ncols = _grid(len(page))
        fig, axes = plt.subplots(nrows, ncols,
                                 figsize=(max(7.0, 4.2 * ncols), max(4.5, 3.2 * nrows + 1.0)),
                                 constrained_layout=True, squeeze=False)
        for ax in axes.flat[len(page):]:
            ax.axis("off")
        for ax, c in zip(axes.flat, page):
            if hist[c].sum() > 0:
                ax.bar(edges[:-1], hist[c], width=np.diff(edges), align="edge", color="tab:blue",
                       edgecolor="tab:blue", lw=0.5)
            ax.set_xscale("log")
            ax.set_xlim(edges[0], edges[-1])
            lines = [f"n = {int(s['relative_deviation_count'][c])}"]
            if int(s["relative_deviation_count"][c]):
                lines += [f"median {s['relative_deviation_quantiles'][c][q50]:.2e}",
                          f"max {s['relative_deviation_max'][c]:.2e}"]
            lines.append(f"< 1e-16: {int(s['deviation_below'][c])}, >= 1: "
                         f"{int(s['deviation_above'][c])}")
            e = int(s["relative_estimate_count"][c])
            if e:
                lines += [f"estimate/T median {s['relative_estimate_quantiles'][c][q50]:.2e}",
                          f"estimate >= |t_s-T|: {int(s['estimate_bounds'][c])} of {e}"]
            ax.text(0.02, 0.97, "\n".join(lines), ha="left", va="top", fontsize=7,
                    transform=ax.transAxes, family="monospace",
                    bbox=dict(facecolor="white", alpha=0.8, lw=0))
            ymax = max(int(hist[c].max()) if hist[c].size else 0, 1)
            ax.set_ylim(0, ymax * 1.8)
            ax.set_title(cell_label(data, c), fontsize=9)
            ax.set_xlabel("|t_s - T| / T", fontsize=8)
            ax.set_ylabel("runs", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        what = "settling-time accuracy |t_s - T|/T (log scale)"
        if len(pages) > 1:
            what += f", page {k + 1} of {len(pages)}"
        _suptitle(fig, data, what)
        figures.append((fig, _page_name("deviation_histograms", k)))
    return figures


def figures_ecdf(data):
    import matplotlib.pyplot as plt
    import numpy as np

    C = data["cells"]
    runs = data["runs"]
    la = line_axis(data)
    if C <= MAX_ECDF_LINES:
        panels = [("every cell" if C > 1 else cell_label(data, 0), list(range(C)), None)]
    elif can_group(data):
        panels = [(title, members, [la]) for title, members in grouped_panels(data)]
    else:  # consecutive cells, MAX_ECDF_LINES per panel
        panels = [(f"cells {k}-{min(k + MAX_ECDF_LINES, C) - 1}",
                   list(range(k, min(k + MAX_ECDF_LINES, C))), None)
                  for k in range(0, C, MAX_ECDF_LINES)]
    single = len(panels) == 1
    figures = []
    pages = _pages(panels, MAX_PANELS)
    for k, page in enumerate(pages):
        nrows, ncols = _grid(len(page)) if not single else (1, 1)
        size = (4.5 * ncols, 3.4 * nrows + 1.0) if not single else (9, 5.5)
        fig, axes = plt.subplots(nrows, ncols, figsize=size, constrained_layout=True,
                                 squeeze=False)
        for ax in axes.flat[len(page):]:
            ax.axis("off")
        for ax, (title, members, label_axes) in zip(axes.flat, page):
            colours = _colours(len(members))
            drawn = False
            for colour, c in zip(colours, members):
                t = _settled_times(data, c)
                present = int((runs["cell"] == c).sum())
                label = cell_label(data, c, label_axes)
                label += f" ({len(t)}/{present} settled)"
                if len(t) and present:
                    y = np.arange(1, len(t) + 1) / present
                    ax.step(np.concatenate([[t[0]], t]), np.concatenate([[0.0], y]),
                            where="post", color=colour, lw=1.4, label=label)
                    drawn = True
                else:
                    ax.plot([], [], color=colour, lw=1.4, ls="--", label=label + ": no curve")
            T = _cell_T(data, members[0])
            if T is not None:
                ax.axvline(T, color="k", ls=":", lw=0.8, zorder=1.5, label=f"T = {T:g}")
            if not drawn:
                ax.text(0.5, 0.5, "no settled run", ha="center", va="center",
                        transform=ax.transAxes, color=pf.ZERO_COLOUR, fontsize=10)
            ax.set_ylim(-0.02, 1.02)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("settling time", fontsize=8)
            ax.set_ylabel("fraction of the cell's runs settled by t", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6 if not single else 7, loc="upper left")
        what = "ECDF of the settling times (from /runs; curves end at settled/runs)"
        if len(pages) > 1:
            what += f", page {k + 1} of {len(pages)}"
        fig.suptitle(f"{data['name']}: {what}\n({_source_note(data)})", fontsize=11)
        figures.append((fig, _page_name("settling_ecdf", k)))
    return figures


def figure_residual_vs_noise(data):
    """Median and 5-95 % band of final_residual against the noise amplitude; None without a
    noise_amplitude axis."""
    import matplotlib.pyplot as plt
    import numpy as np

    if "noise_amplitude" not in data["varying"]:
        return None
    noise = np.asarray(data["values"]["noise_amplitude"], dtype=float)
    frq = np.asarray(data["stats"]["final_residual_quantiles"], dtype=float)
    k_lo, k_med, k_hi = (_quantile_index(data, q) for q in (0.05, 0.5, 0.95))
    if k_med is None:
        raise pf.BadInput(f"{data['path']}: /cells/statistics quantile_levels without 0.5")
    med = frq[:, k_med]
    lo = frq[:, k_lo] if k_lo is not None else med
    hi = frq[:, k_hi] if k_hi is not None else med

    panel_axis = "disturbance_amplitude" if "disturbance_amplitude" in data["varying"] else None
    line_axes = [a for a in data["varying"] if a not in ("noise_amplitude", panel_axis)]
    panel_keys, line_keys = [], []
    for c in range(data["cells"]):
        pk = data["values"][panel_axis][c] if panel_axis else None
        lk = cell_label(data, c, line_axes) if line_axes else data["name"]
        if pk not in panel_keys:
            panel_keys.append(pk)
        if lk not in line_keys:
            line_keys.append(lk)
    colours = _colours(len(line_keys))

    positive = noise[np.isfinite(noise) & (noise > 0)]
    has_zero = bool((noise == 0).any())
    x_zero = (10.0 ** (math.floor(math.log10(positive.min())) - 1)) if len(positive) else 1.0
    y_floor = pf.log_floor(np.concatenate([lo, med, hi]))

    def yv(v):
        v = np.asarray(v, dtype=float)
        return np.where(v > 0, v, np.where(v == 0, y_floor, np.nan))

    n = len(panel_keys)
    fig, axes = plt.subplots(1, n, figsize=(max(8.0, 6.0 * n), 5.0), constrained_layout=True,
                             squeeze=False, sharey=True)
    for ax, pk in zip(axes[0], panel_keys):
        zero_y_used = False
        for j, (colour, lk) in enumerate(zip(colours, line_keys)):
            # The zero-noise markers of the lines side by side (dodged), not on top of each other.
            x0j = x_zero * 10.0 ** (0.06 * (j - (len(line_keys) - 1) / 2))
            cells = [c for c in range(data["cells"])
                     if (panel_axis is None or data["values"][panel_axis][c] == pk)
                     and (cell_label(data, c, line_axes) if line_axes else data["name"]) == lk
                     and math.isfinite(noise[c])]
            cells.sort(key=lambda c: noise[c])
            pos = [c for c in cells if noise[c] > 0]
            zer = [c for c in cells if noise[c] == 0]
            finite_pos = [c for c in pos if np.isfinite(med[c])]
            finite_zer = [c for c in zer if np.isfinite(med[c])]
            label = lk
            if finite_pos:
                band = [c for c in pos if np.isfinite(lo[c]) and np.isfinite(hi[c])]
                if band:
                    ax.fill_between(noise[band], yv(lo[band]), yv(hi[band]), color=colour,
                                    alpha=0.15, lw=0)
                ax.plot(noise[pos], yv(med[pos]), "o-", color=colour, lw=1.5, label=label)
                label = None
            for c in finite_zer:
                m0 = yv([med[c]])[0]
                lo0 = yv([lo[c]])[0] if np.isfinite(lo[c]) else m0
                hi0 = yv([hi[c]])[0] if np.isfinite(hi[c]) else m0
                ax.errorbar([x0j], [m0], yerr=[[max(m0 - lo0, 0)], [max(hi0 - m0, 0)]],
                            fmt="o", mfc="white", color=colour, capsize=3, lw=1.0, label=label)
                label = None
                if finite_pos:
                    first = finite_pos[0]
                    ax.plot([x0j, noise[first]], yv([med[c], med[first]]), ":",
                            color=colour, lw=1.0)
            used = finite_pos + finite_zer
            zero_y_used |= bool(used) and bool(
                (np.concatenate([lo[used], med[used], hi[used]]) == 0).any())
            if cells and not used:
                ax.plot([], [], "o", color=colour, mfc="none",
                        label=f"{lk}: no residual (every run failed)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        if has_zero and len(positive):
            # Broken axis: 0 one decade left of the smallest positive amplitude.
            x_break = math.sqrt(x_zero * positive.min())
            ax.axvline(x_break, color=pf.ZERO_COLOUR, lw=0.8, ls="--")
            ax.text(x_break, 0.0, "//", transform=ax.get_xaxis_transform(), ha="center",
                    va="center", fontsize=12, color=pf.ZERO_COLOUR, clip_on=False)
            values = sorted(set(float(p) for p in positive))
            if len(values) > 6:  # too many to label: the decades
                lo10 = math.ceil(math.log10(values[0]) - 1e-9)
                hi10 = math.floor(math.log10(values[-1]) + 1e-9)
                values = [10.0 ** k for k in range(lo10, hi10 + 1)] or values[:1]
            ticks = [x_zero] + values
            ax.set_xticks(ticks)
            ax.set_xticklabels(["0"] + [f"{t:g}" for t in ticks[1:]])
            ax.minorticks_off()
            ax.set_xlim(x_zero / 2.5, positive.max() * 2.5)
        elif has_zero:
            ax.set_xticks([x_zero])
            ax.set_xticklabels(["0"])
        if zero_y_used:
            ax.axhline(y_floor, color=pf.ZERO_COLOUR, lw=2, alpha=0.6,
                       label=f"residual exactly 0 (drawn at {y_floor:.0e})")
        title = (f"{AXIS_LABELS[panel_axis]} amplitude {_fmt_value(panel_axis, pk)}"
                 if panel_axis else "final residual")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("noise amplitude" + (" (0: hollow markers, left of the break)"
                                           if has_zero else ""))
        ax.set_ylabel("final residual (median; band 5-95 %)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="best")
    _suptitle(fig, data, "final residual vs noise amplitude (settled and not settled runs)")
    return fig


def figure_failures(data):
    import matplotlib.pyplot as plt
    import numpy as np

    s = data["stats"]
    C = data["cells"]
    settled = np.asarray(s["settled"], dtype=float)
    not_settled = np.asarray(s["not_settled"], dtype=float)
    failed = np.asarray(s["failed"], dtype=float)
    present = np.asarray(s["runs"], dtype=float)
    rpc = data["runs_per_cell"]
    missing = np.clip(rpc - present, 0, None) if rpc else np.zeros(C)
    parts = [("settled", settled), ("not settled", not_settled), ("failed", failed)]
    if missing.sum() > 0:
        parts.append(("missing", missing))
    y = np.arange(C)
    fig, ax = plt.subplots(figsize=(10, max(3.5, 1.6 + 0.32 * C)), constrained_layout=True)
    left = np.zeros(C)
    total = max(float((settled + not_settled + failed + missing).max()) if C else 1.0, 1.0)
    for label, v in parts:
        bars = ax.barh(y, v, left=left, color=COUNT_COLOURS[label], label=label,
                       edgecolor="white", lw=0.5, hatch="//" if label == "missing" else None)
        for rect, value in zip(bars, v):
            if value > 0 and value >= 0.06 * total:
                ax.text(rect.get_x() + rect.get_width() / 2, rect.get_y() + rect.get_height() / 2,
                        f"{int(value)}", ha="center", va="center", fontsize=7)
        left += v
    ax.set_yticks(y)
    ax.set_yticklabels([cell_label(data, c) for c in range(C)], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, total * 1.02)
    ax.set_xlabel("runs")
    ax.grid(alpha=0.3, axis="x")
    ax.legend(fontsize=8, loc="lower right", ncol=len(parts),
              bbox_to_anchor=(1.0, 1.0), frameon=False)
    _suptitle(fig, data, "runs per cell by status (failed = solver_failure + event_limit)")
    return fig


def plot_sweep(path, out_dir, pdf=False):
    """Writes the figures of sweep file `path` into out_dir (created); returns their paths."""
    import matplotlib
    matplotlib.use("Agg")

    data = pf.read_sweep(path)
    os.makedirs(out_dir, exist_ok=True)
    stem = data["stem"]
    if data["statistics_source"] == "runs":
        print(f"{path}: no /cells/statistics: statistics computed from /runs "
              f"({len(data['runs']['index'])} rows)", file=sys.stderr)
    if not len(data["runs"]["index"]):
        print(f"{path}: /runs is empty", file=sys.stderr)
    written = []
    for fig, name in figures_histograms(data):
        written += pf.save(fig, out_dir, f"{stem}_{name}", pdf)
    for fig, name in figures_ecdf(data):
        written += pf.save(fig, out_dir, f"{stem}_{name}", pdf)
    deviation = figures_deviation_histograms(data)
    if not deviation:
        print(f"{path}: no |t_s - T|/T statistics in /cells/statistics: no deviation histograms",
              file=sys.stderr)
    for fig, name in deviation:
        written += pf.save(fig, out_dir, f"{stem}_{name}", pdf)
    fig = figure_residual_vs_noise(data)
    if fig is None:
        print(f"{path}: no noise_amplitude axis: no residual-vs-noise figure", file=sys.stderr)
    else:
        written += pf.save(fig, out_dir, f"{stem}_residual_vs_noise", pdf)
    written += pf.save(figure_failures(data), out_dir, f"{stem}_failures", pdf)
    return written


# --------------------------------------------------------------------------------------------


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="sweep_plots.py",
        description="Plot a ptsim sweep file: settling-time histograms and ECDF per cell, final "
                    "residual against noise amplitude, status counts per cell.")
    parser.add_argument("input", metavar="IN", help="sweep file (.h5) of `ptsim sweep`")
    parser.add_argument("-o", "--output-dir", metavar="DIR",
                        help="directory for the figures (created; default: the directory of IN)")
    parser.add_argument("--pdf", action="store_true", help="also write every figure as PDF")
    return parser.parse_args(argv)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    try:
        args = parse_args(argv)
    except SystemExit as e:  # argparse: 0 for --help, 2 for usage errors
        return int(e.code or 0)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import h5py  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        print(f"sweep_plots.py: {e}: run with /usr/bin/python3 (numpy, h5py, matplotlib)",
              file=sys.stderr)
        return pf.EXIT_FAILURE
    out_dir = args.output_dir or os.path.dirname(os.path.abspath(args.input))
    try:
        if os.path.exists(args.input) and not pf.is_sweep_file(args.input):
            raise pf.BadInput(f"{args.input}: not a ptsim sweep file (for run files and "
                               "benchmark JSON: tools/ptsim_plot.py)")
        try:
            os.makedirs(out_dir, exist_ok=True)
        except OSError as e:
            raise pf.BadInput(f"{out_dir}: cannot create the output directory: "
                               f"{e.strerror}") from e
        plot_sweep(args.input, out_dir, args.pdf)
    except pf.BadInput as e:
        print(f"sweep_plots.py: {e}", file=sys.stderr)
        return pf.EXIT_BAD_INPUT
    except Exception as e:  # pylint: disable=broad-except
        print(f"sweep_plots.py: {args.input}: failed: {type(e).__name__}: {e}", file=sys.stderr)
        return pf.EXIT_FAILURE
    return pf.EXIT_SUCCESS


if __name__ == "__main__":
    sys.exit(main())
