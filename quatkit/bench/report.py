"""Turning a benchmark document into text: the terminal table, a Markdown table, the
comparison with an earlier run, and the throughput-versus-N plot with its roofline."""

from __future__ import annotations

import math

from .._files import atomic_path
from .harness import Regression

__all__ = ["header", "table", "format_time", "compare_table", "plot", "PlotUnavailable"]

_COLS = ("op", "N", "library", "time", "±IQR", "Melem/s", "vs scipy", "incl. conv",
         "× bound", "convert", "1st call")
# Below this many elements call overhead, not memory traffic, decides the time.
BOUND_MIN_N = 10_000


def format_time(s: float | None) -> str:
    """Seconds with a unit that keeps 3 significant digits.

    Examples
    --------
    >>> format_time(2.5e-6), format_time(0.0123), format_time(4.0)
    ('2.50 µs', '12.3 ms', '4.00 s')
    """
    if s is None or not math.isfinite(s):
        return "-"
    for unit, f in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if s >= f or unit == "ns":
            v = s / f
            return f"{v:.3g} {unit}" if v >= 10 else f"{v:.2f} {unit}"
    return "-"


def _x(v: float | None) -> str:
    if v is None or not math.isfinite(v):
        return "-"
    return f"{v:.3g}×" if v < 100 else f"{v:.0f}×"


def header(doc: dict) -> list[str]:
    m, v, s = doc["machine"], doc["versions"], doc["settings"]
    bw = m["bandwidth"]
    libs = ", ".join(f"{k} {val}" for k, val in v.items() if val)
    missing = [k for k, val in v.items() if val is None]
    lines = [
        f"quatkit bench: {s['dtype']}, {m['cpu']} ({m['cpu_count']} CPUs), Python {m['python']}",
        f"numba threading layer {m['threading_layer']}, {m['threads']} thread(s)"
        + (", SVML" if m.get("svml") else ", no SVML")
        + f"; OPENBLAS_THREAD_TIMEOUT={m.get('openblas_thread_timeout') or 'unset'}",
        f"versions: {libs}" + (f"; not installed: {', '.join(missing)}" if missing else ""),
        f"memory bandwidth: copy {bw['copy'] / 1e9:.1f} GB/s, triad {bw['triad'] / 1e9:.1f} GB/s"
        f" (arrays of {bw['array_bytes'] >> 20} MiB, median)",
    ]
    return lines


def _row(r: dict, titles: dict) -> list[str]:
    title = titles.get(r["op"], r["op"])
    base = [title, str(r["n"]), r["lib"]]
    if r["status"] != "ok":
        what = {"wrong": "WRONG", "skipped": "skipped", "error": "error"}[r["status"]]
        return base + [f"{what}: {r.get('note', '')}"]
    st = r["stats"]
    iqr = st["iqr"] / st["median"] * 100 if st["median"] > 0 else 0.0
    conv = r.get("convert")
    bound = r.get("x_bound") if r["n"] >= BOUND_MIN_N else None
    first = r.get("first_call") if r["lib"] == "quatkit" else None
    return base + [
        format_time(st["median"]),
        f"{iqr:.0f}%" + (" !" if st["noisy"] else ""),
        f"{r['throughput'] / 1e6:.3g}" if r.get("throughput") else "-",
        _x(r.get("speedup")),
        _x(r.get("speedup_total")),
        _x(bound),
        format_time(conv["median"]) if conv else "-",
        format_time(first),
    ]


def _rows(doc: dict) -> list[list[str]]:
    titles = doc.get("titles", {})
    return [_row(r, titles) for r in doc["results"]]


def table(doc: dict, markdown: bool = False) -> str:
    """The results as an aligned text table, or a Markdown table."""
    rows = _rows(doc)
    if markdown:
        out = ["| " + " | ".join(_COLS) + " |", "|" + "---|" * len(_COLS)]
        for r in rows:
            cells = r if len(r) == len(_COLS) else r + [""] * (len(_COLS) - len(r))
            out.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
        body = "\n".join(out)
    else:
        full = [r for r in rows if len(r) == len(_COLS)]
        width = [max([len(c)] + [len(r[i]) for r in full]) for i, c in enumerate(_COLS)]
        fmt = [f"{{:<{w}}}" if i < 3 else f"{{:>{w}}}" for i, w in enumerate(width)]
        lines = ["  ".join(f.format(c) for f, c in zip(fmt, _COLS, strict=True))]
        last = None
        for r in rows:
            if last is not None and r[0] != last:
                lines.append("")
            last = r[0]
            if len(r) == len(_COLS):
                lines.append("  ".join(f.format(c) for f, c in zip(fmt, r, strict=True)))
            else:
                lines.append("  ".join(f.format(c) for f, c in zip(fmt[:3], r[:3], strict=True))
                             + "  " + r[3])
        body = "\n".join(lines)
    return "\n".join(header(doc) + ["", body, ""] + footer(doc))


def footer(doc: dict) -> list[str]:
    m = doc["machine"]
    llc = m.get("last_level_cache")
    lines = [
        "time: median per call (warm-up excluded); ±IQR: spread, '!' marks a noisy one "
        "(IQR > 20 % of the median); vs scipy: scipy time / this time, same run;",
        "incl. conv: the same including the conversion into each library's objects; "
        "convert: that conversion alone;",
        f"× bound: time / (bytes read and written ÷ copy-or-triad bandwidth), N ≥ {BOUND_MIN_N}"
        + (f"; below 1 where the data fit in the {llc >> 20} MiB cache" if llc else "")
        + ";",
        "1st call: quatkit's first call in this process (kernel compile or cache load).",
    ]
    mem = [(r["alloc_ratio"], r["op"], r["n"]) for r in doc["results"]
           if r.get("alloc_ratio") is not None]
    if mem:
        worst = max(mem)
        lines.append(
            f"memory: quatkit's peak NumPy allocation during one call is at most "
            f"{worst[0]:.3f}× its output ({worst[1]}, N={worst[2]}; traced for N ≥ 10000)"
        )
    st = doc.get("startup")
    if st:
        c, k = st["cold"], st["cached"]
        lines.append(
            f"fresh process, rotate N={st['n']}: import {c['import']:.2f} s; first call "
            f"{c['first_call']:.2f} s with QUATKIT_CACHE=0 (compile), {k['first_call']:.3f} s "
            f"from the cache; whole process {c['process']:.2f} s cold, {k['process']:.2f} s cached"
        )
    for n in doc.get("notes", []):
        lines.append(f"note: {n}")
    return lines


def compare_table(rows: list[Regression], pct: float | None) -> str:
    """Before/after medians of every op timed in both runs, regressions marked."""
    if not rows:
        return "compare: no op was timed in both runs"
    limit = None if pct is None else 1 + pct / 100
    w = max(len(r.label()) for r in rows)
    out = [f"{'op':<{w}}  {'before':>10}  {'after':>10}  {'after/before':>12}"]
    for r in rows:
        flag = "  REGRESSED" if limit is not None and r.ratio > limit else ""
        out.append(f"{r.label():<{w}}  {format_time(r.before):>10}  {format_time(r.after):>10}"
                   f"  {r.ratio:>11.2f}×{flag}")
    return "\n".join(out)


class PlotUnavailable(RuntimeError):
    """matplotlib is not installed."""


def plot(doc: dict, path) -> str:
    """Throughput (elements/s) against N, one panel per op, each library a line, with the
    bandwidth roofline (bandwidth ÷ bytes per element) dashed. Written atomically."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise PlotUnavailable(
            "--plot needs matplotlib, which is not installed: pip install \"quatkit[plot]\""
        ) from None
    from .ops import registry

    ops, _ = registry(())
    by_op: dict[str, dict[str, list]] = {}
    for r in doc["results"]:
        if r["status"] == "ok" and r.get("throughput"):
            by_op.setdefault(r["op"], {}).setdefault(r["lib"], []).append(
                (r["n"], r["throughput"]))
    names = list(by_op)
    cols = min(4, max(1, len(names)))
    rows = max(1, math.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), squeeze=False)
    bw = doc["machine"]["bandwidth"]["best"]
    dtype = doc["settings"]["dtype"]
    # one colour per library across every panel (panels hold different sets of libraries)
    libs = sorted({lib for per_lib in by_op.values() for lib in per_lib})
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colour = {lib: palette[i % len(palette)] for i, lib in enumerate(libs)}
    for ax, name in zip(axes.flat, names, strict=False):
        for lib, pts in sorted(by_op[name].items()):
            pts.sort()
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=lib,
                    color=colour[lib], lw=2.5 if lib == "quatkit" else 1.2)
        if name in ops:
            per = ops[name].bytes(1, dtype)
            ax.axhline(bw / per, color="k", ls="--", lw=1, label="bandwidth bound")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(doc.get("titles", {}).get(name, name), fontsize=10)
        ax.set_xlabel("N")
        ax.set_ylabel("elements / s")
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    if names:
        handles = [plt.Line2D([], [], color=colour[lib], marker="o", label=lib) for lib in libs]
        handles.append(plt.Line2D([], [], color="k", ls="--", label="bandwidth bound"))
        fig.legend(handles=handles, loc="lower right", fontsize=9)
    fig.suptitle(f"quatkit bench, {dtype}, {doc['machine']['threads']} thread(s)")
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
    finally:
        plt.close(fig)
    return path
