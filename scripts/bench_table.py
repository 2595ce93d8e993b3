#!/usr/bin/env python3
"""Today's table of BENCHMARKS.md and its picture, from one run of
`inbetween bench --format json`.

usage: scripts/bench_table.py BENCH.json [--run] [--markdown OUT.md] [--picture OUT.svg|png]
                              [--date YYYY-MM-DD] [--command "..."]

With --run it first runs the benchmark itself (`cargo run --release --
bench --format json -o BENCH.json`), so one command measures and writes.

Per workload (a group of rows of the bench), one line: the fastest CPU row
of the crate, the fastest GPU row, and the peers measured in the same run
(kurbo, splines; the crate's own f64 reference where there is no outside
peer), with the ratios: the crate over its peer, the GPU rows as a share of
the adapter's store-only ceiling and the CPU rows as a share of the write
floor (the machine's measured write bandwidth). The picture draws those
ratios (matplotlib, one bar a workload). Nothing is measured here: every
figure is the run's.
"""
import argparse
import json
import sys

# the workloads in the order of the table, with what one evaluation is
UNITS = {
    "grid": "an evaluation (3-D Catmull-Rom)",
    "catmull-rom 1D": "an evaluation",
    "bezier 1D": "an evaluation",
    "cubic bezier 2D": "an evaluation",
    "arc length 1e-6": "a cubic's length",
    "arc length 1e-9": "a cubic's length",
    "queries": "an evaluation at its own time",
    "arc-length tables": "a table entry",
    "constant-speed crowd": "an agent's frame",
    "crowd frame host cost": "a frame recorded",
    "crowd drawn": "a frame (10⁵ agents)",
    "rotation grid (squad)": "an evaluation with ω",
    "joint matrices": "a skinning matrix",
    "characters": "a walker's frame",
}


def is_peer(variant):
    return variant.startswith(("kurbo", "splines"))


def is_gpu(variant):
    return variant.startswith("gpu")


def is_ceiling(variant):
    return "store-only ceiling" in variant


def comparable(variant):
    """A row of the workload itself: not the f64 reference (a check, on a
    part of the input), the host's recording cost or a part of the work."""
    return (not variant.startswith(("cpu-reference", "host"))
            and not any(w in variant for w in ("no tracks", "path pass", "draw")))


def workloads(rows):
    """(workload, label, rows) in the run's order; a group measured on two
    inputs (the bench's crowd and the demo's) is split by its note's
    first word."""
    out = []
    for r in rows:
        g = r["group"]
        label = g
        if g == "constant-speed crowd":
            label = f"{g} ({r['note'].split(':')[0]})"
        if not out or out[-1][1] != label:
            out.append((g, label, []))
        out[-1][2].append(r)
    return out


def fastest(rows, keep):
    rows = [r for r in rows if keep(r)]
    return max(rows, key=lambda r: r["per_second"]) if rows else None


def summarise(rows):
    """One table line per workload, as a dict of its figures."""
    lines = []
    for group, label, rs in workloads(rows):
        cpu = fastest(rs, lambda r: not is_gpu(r["variant"]) and not is_peer(r["variant"])
                      and comparable(r["variant"]))
        gpu = fastest(rs, lambda r: is_gpu(r["variant"]) and not is_ceiling(r["variant"])
                      and (comparable(r["variant"]) or group.startswith("crowd")))
        peer = fastest(rs, lambda r: is_peer(r["variant"]))
        ours = fastest(rs, lambda r: not is_peer(r["variant"]) and not is_ceiling(r["variant"])
                       and comparable(r["variant"]))
        lines.append({
            "workload": label,
            "group": group,
            "unit": UNITS.get(group, "an evaluation"),
            "cpu": cpu,
            "gpu": gpu,
            "peer": peer,
            "vs_peer": ours["per_second"] / peer["per_second"] if ours and peer else None,
            "ours": ours,
            "gpu_vs_cpu": gpu["per_second"] / cpu["per_second"] if gpu and cpu else None,
            "gpu_ceiling": gpu.get("fraction_of_gpu_ceiling") if gpu else None,
            "cpu_floor": cpu["fraction_of_floor"] if cpu and cpu["bytes_per_evaluation"] > 0 else None,
        })
    return lines


def rate(x):
    if x is None:
        return ""
    return f"{x:.2e}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def cell(r):
    return "" if r is None else f"{rate(r['per_second'])} <br>*{r['variant']}*"


def pct(x):
    return "" if x is None else f"{100 * x:.1f}%"


def markdown(doc, lines, picture, date, command):
    mb = doc["bandwidth_bytes_per_second"] / 1e9
    ceil = doc.get("gpu_store_only_bytes_per_second")
    out = [
        f"Machine: {doc['cpu']}, {doc['threads']} threads; write floor {mb:.1f} GB/s"
        + (f"; GPU: {doc['gpu']}, store-only ceiling {ceil / 1e9:.2f} GB/s" if ceil else f"; GPU: {doc['gpu']}")
        + f". Date: {date}. One run of `{command}` ({doc['seconds']:.0f} s), written out by"
        " `scripts/bench_table.py`. Figures are per second; ratios are taken within the run.",
        "",
        *([f"![The crate against its peers, and the GPU rows against the store-only ceiling]({picture})", ""] if picture else []),
        "| workload | one is | fastest on the CPU, per second | fastest on the GPU | peer in the same run | crate ÷ peer | GPU ÷ CPU | GPU of the store-only ceiling | CPU of the write floor |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for ln in lines:
        vs = "" if ln["vs_peer"] is None else f"{ln['vs_peer']:.2f}×"
        gc = "" if ln["gpu_vs_cpu"] is None else f"{ln['gpu_vs_cpu']:.2f}×"
        out.append(
            f"| {ln['workload']} | {ln['unit']} | {cell(ln['cpu'])} | {cell(ln['gpu'])} | {cell(ln['peer'])} "
            f"| {vs} | {gc} | {pct(ln['gpu_ceiling'])} | {pct(ln['cpu_floor'])} |"
        )
    return "\n".join(out) + "\n"


def draw(lines, path, title):
    import matplotlib

    matplotlib.use("Agg")
    matplotlib.rcParams["svg.hashsalt"] = "inbetween"  # the same run draws the same file
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    panels = [
        ("the crate ÷ its peer (kurbo, splines), log",
         [(f"{ln['workload']}\nvs {ln['peer']['variant'].split(' (')[0]}", ln["vs_peer"]) for ln in lines if ln["vs_peer"]],
         True, "×", "#3b6ea5"),
        ("fastest GPU row ÷ fastest CPU row, log",
         [(ln["workload"], ln["gpu_vs_cpu"]) for ln in lines if ln["gpu_vs_cpu"]], True, "×", "#5b8a3b"),
        ("fastest GPU row, % of the store-only ceiling",
         [(ln["workload"], 100 * ln["gpu_ceiling"]) for ln in lines if ln["gpu_ceiling"] is not None],
         False, "%", "#a55b3b"),
    ]
    tall = max(len(p[1]) for p in panels)
    fig, axes = plt.subplots(1, 3, figsize=(15, 0.38 * tall + 1.8))
    for ax, (label, bars, log, unit, colour) in zip(axes, panels):
        ax.barh(range(len(bars)), [b[1] for b in bars], color=colour)
        if log:
            ax.set_xscale("log")
            ax.axvline(1.0, color="k", lw=0.8)
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_yticks(range(len(bars)), [b[0] for b in bars], fontsize=7)
        ax.invert_yaxis()
        ax.set_xlabel(label, fontsize=8)
        for k, b in enumerate(bars):
            ax.text(b[1], k, f" {b[1]:.2f}{unit}" if unit == "×" else f" {b[1]:.1f}{unit}", va="center", fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, metadata={"Date": None} if path.endswith(".svg") else None)


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("json")
    p.add_argument("--run", action="store_true", help="run `inbetween bench` into JSON first")
    p.add_argument("--markdown", help="write the table here (default: standard output)")
    p.add_argument("--picture", help="draw the ratios into this .svg or .png")
    p.add_argument("--date", default="(date of the run)")
    p.add_argument("--command", default="cargo run --release -- bench --format json -o bench.json")
    a = p.parse_args(argv)
    if a.run:
        import subprocess

        cmd = ["cargo", "run", "--release", "--", "bench", "--format", "json", "-o", a.json]
        subprocess.run(cmd, check=True)
    with open(a.json) as f:
        doc = json.load(f)
    if not doc.get("rows"):
        sys.exit(f"{a.json}: no rows (not the JSON of `inbetween bench --format json`?)")
    lines = summarise(doc["rows"])
    if a.picture:
        draw(lines, a.picture, f"{doc['cpu']}; {doc['gpu']}; {a.date}")
    text = markdown(doc, lines, a.picture, a.date, a.command)
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main(sys.argv[1:])
