#!/usr/bin/env python3
"""Run the footbridge study's cases with qzs and write docs/study-comparison.md.

Every case of docs/study.md has a job in jobs/study/. This script
sweeps each one over the walking band (1.5-3.0 Hz, step 0.03) and over the
study's figure band (1.5-12 Hz), runs the mass sensitivity (Table 7), the
4-vs-20-mode and force-vs-mass checks, the study's design search with its
budget, draws the figures with `qzs plot` and writes the comparison page.

    python3 scripts/study.py                   # full run, rewrites docs/study-comparison.md
    python3 scripts/study.py --quick --out /tmp/page.md   # reduced frequency set, tiny search

The binary is $QZS (default target/release/qzs). Needs pyarrow.
Run from the repository root (paths are relative to it).
"""

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

import pyarrow.parquet as pq

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
JOBS = os.path.join(ROOT, "jobs", "study")

# (case id, job stem, study table, support type, study's reported mm)
CASES = [
    ("4.1", "table4-4.1", "Table 4", "vertical springs", 5.92),
    ("4.2", "table4-4.2", "Table 4", "QZS analytic", 6.56),
    ("4.3", "table4-4.3", "Table 4", "QZS optimized", 5.26),
    ("5.1", "table5-5.1", "Table 5", "QZS optimized", 1.01),
    ("5.2", "table5-5.2", "Table 5", "QZS optimized", 1.08),
    ("5.3", "table5-5.3", "Table 5", "QZS optimized", 1.05),
    ("5.4", "table5-5.4", "Table 5", "QZS analytic", 0.56),
    ("5.5", "table5-5.5", "Table 5", "QZS analytic", 0.68),
    ("5.6", "table5-5.6", "Table 5", "QZS analytic", 0.39),
    ("5.7", "table5-5.7", "Table 5", "vertical springs", 1.25),
    ("5.8", "table5-5.8", "Table 5", "vertical springs", 1.34),
    ("5.9", "table5-5.9", "Table 5", "vertical springs", 1.20),
    ("6.1", "table6-6.1", "Table 6", "vertical springs", 1.09),
    ("6.2", "table6-6.2", "Table 6", "QZS analytic", 0.56),
    ("8.1", "table8-8.1", "Table 8", "vertical springs, optimized", 0.95),
]
# Table 7: (row id, base case, job stem, f_p, {mass: reported mm})
MASS_CASES = [
    ("7/5.1", "5.1", "table7-5.1", 5.55, {73.85: 0.91, 55.0: 0.67, 90.0: 1.11}),
    ("7/5.4", "5.4", "table7-5.4", 5.85, {73.85: 0.56, 55.0: 0.42, 90.0: 0.68}),
]
MASSES = [73.85, 55.0, 90.0]
# Groups of designs the study compares (same k_v and λ within a group).
GROUPS = [
    ("Table 4, no dashpots (k_v ≈ 490–535 kN/m)", ["4.1", "4.2", "4.3"]),
    ("Table 5, θ0 = 42.5°, k_v = 362.78 kN/m, λ = 19 811 N·s/m", ["5.1", "5.4", "5.7"]),
    ("Table 5, θ0 = 45°, k_v = 344.93 kN/m, λ = 15 530 N·s/m", ["5.2", "5.5", "5.8"]),
    ("Table 5, θ0 = 49°, k_v = 324.20 kN/m, λ = 30 000 N·s/m", ["5.3", "5.6", "5.9"]),
    ("Table 6, θ0 = 30°, k_v = 490 kN/m, λ = 19 811 N·s/m", ["6.1", "6.2"]),
    ("Tables 5, 6, 8: every case with dashpots", ["5.1", "5.2", "5.3", "5.4", "5.5", "5.6", "5.7", "5.8", "5.9", "6.1", "6.2", "8.1"]),
]
MEASURES = [
    ("study", "study's reported deflection"),
    ("defl", "total deflection"),
    ("flex", "bending-only deflection"),
    ("stroke", "support stroke"),
    ("acc", "acceleration"),
]

FULL = {
    "walk": "{ from = 1.5, to = 3.0, step = 0.03 }",
    "wide": "{ from = 1.5, to = 12.0, step = 0.05 }",
    "walk_desc": "1.5–3.0 Hz, step 0.03 Hz (51 values)",
    "wide_desc": "1.5–12 Hz, step 0.05 Hz (211 values)",
    "search_set": [],
}
QUICK = {
    "walk": "{ from = 1.5, to = 3.0, step = 0.75 }",
    "wide": "{ from = 1.5, to = 12.0, step = 1.5 }",
    "walk_desc": "1.5–3.0 Hz, step 0.75 Hz (3 values; --quick)",
    "wide_desc": "1.5–12 Hz, step 1.5 Hz (8 values; --quick)",
    "search_set": [
        "optimize.population=6",
        "optimize.generations=2",
        "optimize.fp_hz={ from = 1.5, to = 3.0, count = 4 }",
        "optimize.response_fp_hz={ from = 1.5, to = 12.0, count = 8 }",
        "optimize.local_max_evaluations=10",
    ],
}


class Runner:
    """Runs the qzs binary; every command line is kept for the page."""

    def __init__(self, qzs, threads, work):
        self.qzs = qzs
        self.threads = threads
        self.work = work

    def run(self, args):
        cmd = [self.qzs] + args
        res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if res.returncode != 0:
            sys.stderr.write(res.stdout + res.stderr)
            raise SystemExit(f"study.py: command failed ({res.returncode}): {' '.join(cmd)}")
        return res.stdout

    def sweep(self, job_text, name, sets=()):
        """Sweeps job_text (written to WORK/name.toml) into WORK/name; returns the folder."""
        job = os.path.join(self.work, name + ".toml")
        with open(job, "w") as f:
            f.write(job_text)
        out = os.path.join(self.work, name)
        shutil.rmtree(out, ignore_errors=True)
        args = ["sweep", job, "--out", out, "--threads", str(self.threads), "--progress", "quiet"]
        for s in sets:
            args += ["--set", s]
        self.run(args)
        return out


def read_job(stem):
    with open(os.path.join(JOBS, stem + ".toml")) as f:
        return f.read()


def with_fp_axis(text, spec):
    """The job text with its "pedestrian.fp_hz" grid axis replaced by spec."""
    new, n = re.subn(r'(?m)^"pedestrian\.fp_hz"\s*=.*$', f'"pedestrian.fp_hz" = {spec}', text)
    if n != 1:
        raise SystemExit("study.py: job has no single pedestrian.fp_hz axis")
    return new


def job_value(text, key):
    """A numeric key of the [support] section (the study's jobs set both ends there)."""
    m = re.search(r"(?m)^" + re.escape(key) + r"\s*=\s*([-+0-9.eE]+)", text)
    return float(m.group(1)) if m else None


def design_row(folder):
    return pq.read_table(os.path.join(folder, "designs.parquet")).to_pylist()[0]


def runs_rows(folder):
    return pq.read_table(os.path.join(folder, "runs.parquet")).to_pylist()


def worst(row):
    """Worst-case responses of one design row of designs.parquet."""
    sl, sr = row["worst_max_stroke_left_m"], row["worst_max_stroke_right_m"]
    return {
        "defl": row["worst_max_defl_m"],
        "fp_defl": row["fp_at_worst_max_defl_hz"],
        "flex": row["worst_max_flex_m"],
        "fp_flex": row["fp_at_worst_max_flex_hz"],
        "stroke": None if sl is None else max(sl, sr),
        "acc": row["worst_max_acc_m_s2"],
        "fp_acc": row["fp_at_worst_max_acc_hz"],
        "mtvv": row.get("worst_mtvv_acc_m_s2"),
        "all_ok": row["all_ok"],
        "runs_total": row["runs_total"],
        "runs_ok": row["runs_ok"],
        "status": row["design_status"],
        "k_lin": row["k_lin_left_n_per_m"],
        "beta_s": row["beta_s"],
        "k_v": row["k_v_n_per_m"],
        "k_h": row["k_h_n_per_m"],
        "z_s": row["z_s_left_m"],
        "f1": row["f1_hz"],
        "f2": row["f2_hz"],
    }


def mm(x, digits=2):
    return "–" if x is None else f"{x * 1e3:.{digits}f}"


def num(x, fmt="{:.3f}"):
    return "–" if x is None else fmt.format(x)


def pct(a, b):
    """100·(a − b)/b."""
    if a is None or b is None or b == 0:
        return None
    return 100.0 * (a - b) / b


def ranking(ids, key_of):
    vals = [(key_of(i), i) for i in ids]
    vals = [(v, i) for v, i in vals if v is not None]
    vals.sort()
    return " < ".join(i for _, i in vals)


def order(ids, key_of):
    vals = sorted((key_of(i), i) for i in ids)
    return [i for _, i in vals]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="reduced frequency set and a tiny design search (for tests)")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "study-comparison.md"), help="page to write")
    ap.add_argument("--img-dir", default=None, help="figure folder (default: img/study next to the page)")
    ap.add_argument("--work", default=None, help="folder for the sweeps (default: a temporary folder, removed)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--no-figures", action="store_true", help="skip the figures")
    args = ap.parse_args()

    qzs = os.environ.get("QZS", os.path.join(ROOT, "target", "release", "qzs"))
    if not os.path.isabs(qzs):
        qzs = os.path.join(os.getcwd(), qzs)
    if not os.access(qzs, os.X_OK):
        raise SystemExit(f"study.py: no qzs binary at {qzs} (build it: cargo build --release -p qzs-cli, or set QZS)")
    out_page = os.path.abspath(args.out)
    img_dir = os.path.abspath(args.img_dir or os.path.join(os.path.dirname(out_page), "img", "study"))
    cfg = QUICK if args.quick else FULL
    tmp = None
    work = args.work
    if work is None:
        tmp = tempfile.mkdtemp(prefix="qzs-study-")
        work = tmp
    os.makedirs(work, exist_ok=True)
    r = Runner(qzs, args.threads, os.path.abspath(work))
    version = r.run(["--version"]).strip()

    # 1. Every case over the walking band: the study's model (4 modes, moving mass),
    #    20 modes, moving force; and over the figure band.
    res, res20, resf, wide, params = {}, {}, {}, {}, {}
    rest4, rest20 = {}, {}
    for cid, stem, _table, _sup, _rep in CASES:
        text = read_job(stem)
        params[cid] = {"theta0": job_value(text, "theta0_deg"), "lambda": job_value(text, "lambda_n_s_per_m"),
                       "kind": "qzs" if 'kind = "qzs"' in text else "linear"}
        walk = with_fp_axis(text, cfg["walk"])
        res[cid] = worst(design_row(r.sweep(walk, stem + "-walk")))
        res20[cid] = worst(design_row(r.sweep(walk, stem + "-walk-n20", ["solver.modes=20"])))
        resf[cid] = worst(design_row(r.sweep(walk, stem + "-walk-force", ['pedestrian.load_model="force"'])))
        # The same with the engine's default transfer (the walker steps on and off over
        # one step, docs/model.md §4) instead of the study's sudden arrival: 4 and 20 modes.
        step = ['pedestrian.transfer_s="step"']
        rest4[cid] = worst(design_row(r.sweep(walk, stem + "-walk-step", step)))
        rest20[cid] = worst(design_row(r.sweep(walk, stem + "-walk-step-n20", step + ["solver.modes=20"])))
        wide[cid] = r.sweep(with_fp_axis(text, cfg["wide"]), stem + "-wide")
        # The walker's weight alone (no harmonics) at 2 Hz (1.5 m/s): the static part of the response.
        wt = json.loads(r.run(["simulate", os.path.join(JOBS, stem + ".toml"), "--set", "pedestrian.harmonics=0",
                               "--set", "pedestrian.fp_hz=2.0", "--json"]))
        res[cid]["weight_defl"] = wt["max_defl_m"]
        res[cid]["weight_flex"] = wt["max_flex_m"]
        print(f"case {cid}: worst total {mm(res[cid]['defl'])} mm", file=sys.stderr)
    wide_worst = {cid: worst(design_row(folder)) for cid, folder in wide.items()}

    # 2. Table 7: mass sensitivity at the study's f_p.
    mass_res = {}
    for rid, base, stem, fp, _rep in MASS_CASES:
        rows = runs_rows(r.sweep(read_job(stem), stem))
        for row in rows:
            m = round(row["mass_kg"], 2)
            mass_res[(rid, m)] = row
    # 3. Figure-kind checks over the figure band (case 5.4).
    fig13 = r.sweep(with_fp_axis(read_job("fig13-force-vs-mass"), cfg["wide"]), "fig13")
    fig15 = r.sweep(with_fp_axis(read_job("fig15-modes"), cfg["wide"]), "fig15")
    fig13_rows = pq.read_table(os.path.join(fig13, "designs.parquet")).to_pylist()
    fig15_rows = pq.read_table(os.path.join(fig15, "designs.parquet")).to_pylist()
    # Fig. 6: the frequencies at k_h,QZSS with k_v = k_v* and with the printed 490.3 kN/m.
    modes_exact = json.loads(r.run(["modes", "--set", "support.theta0_deg=30", "--set", "support.beta_s=1.0",
                                    "--set", 'support.k_v_n_per_m="analytic"', "--json"]))
    modes_printed = json.loads(r.run(["modes", os.path.join(JOBS, "fig06-frequencies.toml"),
                                      "--set", "support.k_h_n_per_m=1220000.0", "--json"]))

    # 4. The study's design search with its budget.
    search_dir = os.path.join(r.work, "search")
    shutil.rmtree(search_dir, ignore_errors=True)
    sargs = ["optimize", os.path.join(JOBS, "search.toml"), "--out", search_dir, "--threads", str(args.threads)]
    for s in cfg["search_set"]:
        sargs += ["--set", s]
    r.run(sargs)
    with open(os.path.join(search_dir, "best.json")) as f:
        best = json.load(f)
    best_resp = pq.read_table(os.path.join(search_dir, "best_response.parquet")).to_pylist()
    # The best design over the walking band, as a sweep like the cases.
    best_text = open(os.path.join(search_dir, "best.toml")).read()
    best_text += "\n[grid]\n\"pedestrian.fp_hz\" = " + cfg["walk"] + "\n"
    best_walk = worst(design_row(r.sweep(best_text, "search-best-walk")))

    # 5. Figures.
    figs = []
    if not args.no_figures:
        figs = make_figures(r, img_dir, wide, fig13, fig15, out_page)

    page = render(locals_for_render(**locals()))
    os.makedirs(os.path.dirname(out_page), exist_ok=True)
    with open(out_page, "w") as f:
        f.write(page)
    print(f"wrote {out_page}", file=sys.stderr)
    if tmp:
        shutil.rmtree(tmp, ignore_errors=True)


def merged_runs(folders, path):
    """One runs.parquet with design_id = position in folders, for `qzs plot response`."""
    import pyarrow as pa

    tables = []
    schema = None
    for i, folder in enumerate(folders):
        t = pq.read_table(os.path.join(folder, "runs.parquet"))
        if schema is None:
            schema = t.schema
        t = t.set_column(t.schema.get_field_index("design_id"), "design_id", pa.array([i] * t.num_rows, pa.uint64()))
        tables.append(t.select(schema.names).cast(schema))
    pq.write_table(pa.concat_tables(tables), path)
    return path


def make_figures(r, img_dir, wide, fig13, fig15, out_page):
    os.makedirs(img_dir, exist_ok=True)
    size = ["--width", "900", "--height", "500"]
    figs = []

    def rel(p):
        return os.path.relpath(p, os.path.dirname(out_page))

    def add(name, caption, cmd):
        path = os.path.join(img_dir, name)
        r.run(cmd + ["--out", path] + size)
        figs.append((caption, rel(path)))

    groups = [
        ("table4", ["4.1", "4.2", "4.3"], "Fig. 5 kind: cases 4.1–4.3 (no dashpots)"),
        ("table5", ["5.1", "5.4", "5.7"], "Figs. 7/8 kind: cases 5.1, 5.4, 5.7 (with dashpots)"),
    ]
    for tag, ids, title in groups:
        merged = merged_runs([wide[i] for i in ids], os.path.join(r.work, f"merged-{tag}.parquet"))
        labels = []
        for i in ids:
            sup = next(c[3] for c in CASES if c[0] == i)
            labels += ["--label", f"case {i} ({sup})"]
        design_args = []
        for k in range(len(ids)):
            design_args += ["--design", str(k)]
        for resp, what in [("max_defl_m", "total deflection"), ("max_flex_m", "bending-only deflection"),
                           ("max_acc_m_s2", "acceleration")]:
            add(f"response-{tag}-{resp}.png", f"{title}: {what} against f_p",
                ["plot", "response", merged] + design_args + labels + ["--response", resp,
                 "--title", f"{title}: {what}"])
    add("frequencies-theta30.png", "Fig. 6 kind: f1..f4 against k_h at θ0 = 30°, k_v = 490.3 kN/m",
        ["plot", "frequencies", os.path.join(JOBS, "fig06-frequencies.toml"), "--k-h", "100000:2000000:191",
         "--title", "Natural frequencies against k_h, θ0 = 30°, k_v = 490.3 kN/m"])
    f13 = os.path.join(fig13, "runs.parquet")
    add("force-vs-mass.png", "Fig. 13 kind: moving force against moving mass, case 5.4",
        ["plot", "response", f13, "--design", "0", "--design", "1", "--label", "moving force", "--label",
         "moving mass", "--title", "Case 5.4: moving force against moving mass (total deflection)"])
    f15 = os.path.join(fig15, "runs.parquet")
    add("modes-4-vs-20.png", "Fig. 15 kind: 4 modes against 20, case 5.4",
        ["plot", "response", f15, "--design", "0", "--design", "1", "--label", "4 modes", "--label", "20 modes",
         "--title", "Case 5.4: 4 modes against 20 (total deflection)"])
    for fp in ("2.5", "5.0"):
        th = os.path.join(r.work, f"th-{fp}.parquet")
        r.run(["simulate", os.path.join(JOBS, "fig09-history.toml"), "--set", f"pedestrian.fp_hz={fp}", "--out", th])
        path = os.path.join(img_dir, f"history-{fp}.png")
        r.run(["plot", "history", th, "--out", path, "--width", "900", "--height", "600",
               "--title", f"Case 5.4 at f_p = {fp} Hz"])
        figs.append((f"Figs. 9–12 kind: case 5.4, time history at f_p = {fp} Hz with running RMS", rel(path)))
    return figs


def locals_for_render(**kw):
    return kw


def render(v):
    cfg, res, res20, resf, params = v["cfg"], v["res"], v["res20"], v["resf"], v["params"]
    wide_worst, mass_res = v["wide_worst"], v["mass_res"]
    study = {c[0]: c[4] for c in CASES}
    sup = {c[0]: c[3] for c in CASES}
    table = {c[0]: c[2] for c in CASES}
    L = []
    w = L.append
    w("# The footbridge study's cases run by qzs")
    w("")
    w("<!-- Generated by `python3 scripts/study.py` (docs/study-comparison.md and docs/img/study/). "
      "Do not edit by hand: change the jobs in jobs/study/ or the script and run it again. -->")
    w("")
    w(f"Generated by `python3 scripts/study.py`{' --quick' if v['args'].quick else ''} with {v['version']}. "
      "Every case of the footbridge study (the paper that [docs/model.md](model.md) follows; its cases are "
      "listed in [docs/study.md](study.md)) has a job in [`jobs/study/`](../jobs/study/); the script sweeps them, "
      "reads `designs.parquet` and writes this page. The study's numbers are printed next to "
      "qzs's, not used to tune anything.")
    w("")
    w("**What qzs had to assume** (the study does not state it; written in every job): walking speed "
      "v = 0.75 m · f_p; harmonic phases 0; end time L/v + 2 s; the load applied as a step when the "
      "walker enters; static load S = m·L·g/2 = 122 625 N per support; bars 0.5 m, 3 bars. "
      "The supports use the study's printed k_v and k_h (kN/m converted to N/m), so the 'analytic' "
      "cases have β_s slightly below 1 (the printed values are rounded). "
      "Bridge, pedestrian (73.85 kg, moving mass, 4 harmonics) and 4 modes as in the study.")
    w("")
    w(f"Walking band (the worst case of every table): {cfg['walk_desc']}. "
      f"Figure band: {cfg['wide_desc']}.")
    w("")
    w("Columns: **study** = the study's maximum mid-span deflection; **total** = qzs's worst-case "
      "max |w(L/2)| over the band (what the study's tables claim to report); **bending** = worst "
      "max |w(L/2) − (w(0)+w(L))/2|, the deck's bending alone; **stroke** = worst support travel "
      "max |u| (either end); **acc** = worst mid-span acceleration; **f_p** = pacing frequency of the "
      "worst total; **k_lin** = the support's linearized stiffness at its static equilibrium; **weight only** = "
      "the total deflection under the walker's weight alone (`--set pedestrian.harmonics=0`, f_p = 2 Hz, "
      "v = 1.5 m/s), the part of the response no pacing frequency can remove.")
    w("")

    # Main table.
    w("## Tables 4, 5, 6 and 8: worst case over the walking band")
    w("")
    w("| case | table | support | k_v kN/m | k_h kN/m | β_s | θ0 ° | λ N·s/m | k_lin kN/m | study mm | "
      "qzs total mm | bending mm | stroke mm | acc m/s² | f_p Hz | weight only mm | runs ok |")
    w("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for cid, _stem, tab, s, rep in CASES:
        x, p = res[cid], params[cid]
        qz = p["kind"] == "qzs"
        w(f"| {cid} | {tab} | {s} | {x['k_v'] / 1e3:.2f} | {num(x['k_h'] / 1e3 if qz else None, '{:.2f}')} | "
          f"{num(x['beta_s'] if qz else None, '{:.4f}')} | {num(p['theta0'] if qz else None, '{:g}')} | "
          f"{p['lambda']:.0f} | {x['k_lin'] / 1e3:.2f} | {rep:.2f} | {mm(x['defl'])} | {mm(x['flex'], 3)} | "
          f"{mm(x['stroke'])} | {num(x['acc'])} | {num(x['fp_defl'], '{:.2f}')} | {mm(x['weight_defl'])} | "
          f"{x['runs_ok']}/{x['runs_total']} |")
    w("")
    w("The same cases over the study's figure band (worst case over 1.5–12 Hz):")
    w("")
    w("| case | study mm (walking band) | qzs total mm | f_p Hz | bending mm | f_p Hz | stroke mm | acc m/s² | f_p Hz |")
    w("|---|---|---|---|---|---|---|---|---|")
    for cid, *_ in CASES:
        x = wide_worst[cid]
        w(f"| {cid} | {study[cid]:.2f} | {mm(x['defl'])} | {num(x['fp_defl'], '{:.2f}')} | {mm(x['flex'], 3)} | "
          f"{num(x['fp_flex'], '{:.2f}')} | {mm(x['stroke'])} | {num(x['acc'])} | {num(x['fp_acc'], '{:.2f}')} |")
    w("")

    # Rankings.
    def key(measure):
        if measure == "study":
            return lambda i: study[i]
        return lambda i: res[i][measure]

    w("## Ranking of the support types")
    w("")
    w("Within each group of designs the study compares, best (smallest) first. "
      "✔ = the same order as the study's reported deflection.")
    w("")
    w("| group | " + " | ".join(m[1] for m in MEASURES) + " |")
    w("|---|" + "---|" * len(MEASURES))
    for gname, ids in GROUPS:
        ref = order(ids, key("study"))
        cells = []
        for m, _ in MEASURES:
            o = order(ids, key(m))
            mark = "" if m == "study" else (" ✔" if o == ref else "")
            cells.append(" < ".join(o) + mark)
        w(f"| {gname} | " + " | ".join(cells) + " |")
    w("")
    w("By support type, averaged over Table 5 (three designs each):")
    w("")
    w("| support type | study mm | qzs total mm | bending mm | stroke mm | acc m/s² |")
    w("|---|---|---|---|---|---|")
    types = [("QZS analytic", ["5.4", "5.5", "5.6"]), ("QZS optimized", ["5.1", "5.2", "5.3"]),
             ("vertical springs", ["5.7", "5.8", "5.9"])]

    def mean(ids, f):
        return sum(f(i) for i in ids) / len(ids)

    for tname, ids in types:
        w(f"| {tname} | {mean(ids, lambda i: study[i]):.2f} | {mean(ids, lambda i: res[i]['defl']) * 1e3:.2f} | "
          f"{mean(ids, lambda i: res[i]['flex']) * 1e3:.3f} | {mean(ids, lambda i: res[i]['stroke']) * 1e3:.2f} | "
          f"{mean(ids, lambda i: res[i]['acc']):.3f} |")
    w("")

    # Table 7.
    w("## Table 7: sensitivity to the pedestrian mass")
    w("")
    w("One run at the study's f_p for each mass (jobs/study/table7-*.toml).")
    w("")
    w("| row | case | f_p Hz | mass kg | study mm | qzs total mm | bending mm | stroke mm | acc m/s² | "
      "study ratio to 73.85 kg | qzs ratio (total) | qzs ratio (bending) |")
    w("|---|---|---|---|---|---|---|---|---|---|---|---|")
    mass_ratio = {}
    for rid, base, _stem, fp, rep in MASS_CASES:
        ref = mass_res[(rid, 73.85)]
        for m in MASSES:
            row = mass_res[(rid, m)]
            stroke = max(row["max_stroke_left_m"], row["max_stroke_right_m"])
            rs = rep[m] / rep[73.85]
            rq = row["max_defl_m"] / ref["max_defl_m"]
            rf = row["max_flex_m"] / ref["max_flex_m"]
            mass_ratio[(rid, m)] = (rs, rq, rf)
            w(f"| {rid} {m:g} kg | {base} | {fp:.2f} | {m:g} | {rep[m]:.2f} | {mm(row['max_defl_m'])} | "
              f"{mm(row['max_flex_m'], 3)} | {mm(stroke)} | {num(row['max_acc_m_s2'])} | {rs:.3f} | {rq:.3f} | {rf:.3f} |")
    w("")

    # 4 vs 20 modes, force vs mass.
    w("## 4 modes against 20, moving force against moving mass")
    w("")
    w("Every case over the walking band, run three ways: the study's model (4 modes, moving mass), "
      "20 modes (`--set solver.modes=20`), moving force (`--set pedestrian.load_model=\"force\"`). "
      "Differences in % of the study's model.")
    w("")
    w("| case | total mm (4, mass) | 20 modes: total | bending | acc | force: total | bending | acc |")
    w("|---|---|---|---|---|---|---|---|")
    d20, dforce, d20acc = [], [], []
    for cid, *_ in CASES:
        a, b, c = res[cid], res20[cid], resf[cid]
        p = [pct(b["defl"], a["defl"]), pct(b["flex"], a["flex"]), pct(b["acc"], a["acc"]),
             pct(c["defl"], a["defl"]), pct(c["flex"], a["flex"]), pct(c["acc"], a["acc"])]
        d20.append(abs(p[0]))
        d20acc.append(abs(p[2]))
        dforce.append(max(abs(p[3]), abs(p[4])))
        w(f"| {cid} | {mm(a['defl'])} | " + " | ".join(num(q, "{:+.2f} %") for q in p) + " |")
    w("")
    w("The same cases with the engine's default transfer (`pedestrian.transfer_s = \"step\"`: the walker "
      "steps on and off over one step, docs/model.md §4) instead of the study's sudden arrival "
      "(`transfer_s = 0` in jobs/study/): 4 against 20 modes. The sudden arrival rings every mode, so "
      "above the acceleration grows with the mode count; with the transfer it converges.")
    w("")
    w("| case | total mm (4, step) | acc m/s² (4, step) | 20 modes: total | bending | acc | mtvv |")
    w("|---|---|---|---|---|---|---|")
    d20acc_step = []
    for cid, *_ in CASES:
        a, b = v["rest4"][cid], v["rest20"][cid]
        p = [pct(b["defl"], a["defl"]), pct(b["flex"], a["flex"]), pct(b["acc"], a["acc"]),
             pct(b["mtvv"], a["mtvv"])]
        d20acc_step.append(abs(p[2]))
        w(f"| {cid} | {mm(a['defl'])} | {num(a['acc'])} | " + " | ".join(num(q, "{:+.2f} %") for q in p) + " |")
    w("")
    w(f"Largest change of the worst acceleration from 4 to 20 modes: {max(d20acc):.1f} % with the sudden "
      f"arrival, {max(d20acc_step):.2f} % with the default transfer.")
    w("")
    f13 = {row.get("load_model"): worst(row) for row in v["fig13_rows"]}
    f15 = {int(row.get("modes")) if row.get("modes") is not None else i: worst(row)
           for i, row in enumerate(v["fig15_rows"])}
    w("Over the figure band (case 5.4, jobs/study/fig13-force-vs-mass.toml and fig15-modes.toml): "
      f"worst total {mm(f13['force']['defl'])} mm (force) against {mm(f13['mass']['defl'])} mm (mass), "
      f"{num(pct(f13['force']['defl'], f13['mass']['defl']), '{:+.2f} %')}; "
      f"{mm(f15[4]['defl'])} mm (4 modes) against {mm(f15[20]['defl'])} mm (20 modes), "
      f"{num(pct(f15[20]['defl'], f15[4]['defl']), '{:+.2f} %')}; worst acceleration "
      f"{num(f15[4]['acc'])} against {num(f15[20]['acc'])} m/s² "
      f"({num(pct(f15[20]['acc'], f15[4]['acc']), '{:+.1f} %')}).")
    w("")

    # Fig 6.
    me, mp = v["modes_exact"], v["modes_printed"]
    w("## Fig. 6: frequencies at k_h,QZSS")
    w("")
    w(f"θ0 = 30°, k_v = k_v* = {me['k_v_n_per_m'] / 1e3:.2f} kN/m, k_h = k_h,QZSS = {me['k_h_n_per_m'] / 1e3:.2f} kN/m "
      f"(β_s = 1): f1..f4 = {', '.join(f'{f:.4f}' for f in me['frequencies_hz'])} Hz. "
      f"With the study's printed k_v = 490.3 kN/m and k_h = 1220 kN/m: "
      f"{', '.join(f'{f:.4f}' for f in mp['frequencies_hz'])} Hz "
      f"(k_lin = {mp['k_lin_left_n_per_m'] / 1e3:.2f} kN/m: the rounding leaves the support slightly off the ideal QZS point).")
    w("")

    # Search.
    best, bw, br = v["best"], v["best_walk"], v["best_resp"]
    bv, bd = best["variables"], best["derived"]
    search_desc = ("population 50, 50 generations, 51 f_p, then Nelder–Mead (the study's budget)"
                   if not v["args"].quick else "a tiny budget under --quick: " + ", ".join(cfg["search_set"]))
    w("## The study's design search")
    w("")
    w(f"`qzs optimize jobs/study/search.toml` ({search_desc}): minimize the worst total deflection over the "
      "walking band over θ0 ∈ [5°, 60°], k_h ∈ [100, 2000] kN/m, λ ∈ [0, 50] kN·s/m with k_v = k_v*(θ0) "
      "and 0.7 ≤ β_s ≤ 1.")
    w("")
    w("| design | θ0 ° | k_v kN/m | k_h kN/m | β_s | λ N·s/m | study mm | qzs total mm | bending mm | stroke mm | acc m/s² |")
    w("|---|---|---|---|---|---|---|---|---|---|---|")
    w(f"| qzs's optimum ({best['evaluations']} evaluations, feasible = {str(best['feasible']).lower()}) | "
      f"{bv['theta0_deg']:.2f} | {bd['k_v_n_per_m'] / 1e3:.2f} | {bd['k_h_n_per_m'] / 1e3:.2f} | {bd['beta_s']:.3f} | "
      f"{bv['lambda_n_s_per_m']:.0f} | – | {mm(bw['defl'])} | {mm(bw['flex'], 3)} | {mm(bw['stroke'])} | {num(bw['acc'])} |")
    for cid in ["5.1", "5.2", "5.3", "4.3"]:
        x, p = res[cid], params[cid]
        w(f"| study's case {cid} | {p['theta0']:g} | {x['k_v'] / 1e3:.2f} | {x['k_h'] / 1e3:.2f} | {x['beta_s']:.3f} | "
          f"{p['lambda']:.0f} | {study[cid]:.2f} | {mm(x['defl'])} | {mm(x['flex'], 3)} | {mm(x['stroke'])} | {num(x['acc'])} |")
    okr = [row for row in br if row["status"] == "ok"]
    if okr:
        top = max(okr, key=lambda row: row["max_defl_m"])
        w("")
        w(f"The optimum over the figure band (best_response.parquet, {len(br)} f_p): worst total "
          f"{mm(top['max_defl_m'])} mm at {top['fp_hz']:.2f} Hz.")
    w("")

    # Conclusions.
    w("## The study's conclusions: supported or not")
    w("")
    for line in conclusions(v, res, res20, resf, study, wide_worst, mass_ratio, d20, d20acc, dforce, me, bw):
        w(line)
    w("")

    # Why.
    w("## Where and why qzs differs (docs/model.md §8)")
    w("")
    qzs_dash = [c for c in ["5.1", "5.2", "5.3", "5.4", "5.5", "5.6", "6.2"]]
    lo = min(res[c]["defl"] for c in qzs_dash) * 1e3
    hi = max(res[c]["defl"] for c in qzs_dash) * 1e3
    klo = min(res[c]["k_lin"] for c in qzs_dash) / 1e3
    khi = max(res[c]["k_lin"] for c in qzs_dash) / 1e3
    flo = min(res[c]["flex"] for c in qzs_dash) * 1e3
    fhi = max(res[c]["flex"] for c in qzs_dash) * 1e3
    wlo = min(res[c]["weight_defl"] for c in qzs_dash) * 1e3
    whi = max(res[c]["weight_defl"] for c in qzs_dash) * 1e3
    springs = ["5.7", "5.8", "5.9", "6.1"]
    sflo = min(res[c]["flex"] for c in springs) * 1e3
    sfhi = max(res[c]["flex"] for c in springs) * 1e3
    w(f"- **Near β_s = 1 the supports have almost no linear stiffness.** The QZS cases with dashpots have "
      f"k_lin = {klo:.1f}–{khi:.1f} kN/m at equilibrium, against 324–490 kN/m for the vertical springs. "
      "The walker's static weight alone (724 N) then moves the whole deck on its supports until the hardening "
      "(cubic) part of the force law carries it: with the harmonics switched off, the weight alone gives "
      f"{wlo:.1f}–{whi:.1f} mm of total mid-span deflection, and the worst total over the walking band is "
      f"{lo:.1f}–{hi:.1f} mm, almost all of it rigid-body travel of the deck (see the stroke column). "
      "The study's tables report 0.4–1.3 mm for the same cases; with the stated inputs that cannot be "
      "reproduced by any choice of walking speed, phases or end time, since the static part alone is larger.")
    w(f"- **The bending of the deck hardly depends on the support.** The bending-only deflection is "
      f"{flo:.3f}–{fhi:.3f} mm for the QZS cases with dashpots and {sflo:.3f}–{sfhi:.3f} mm for the vertical "
      "springs with dashpots: the same order as the study's numbers, but the QZS supports do not reduce it; they "
      "increase the total deflection and the support stroke.")
    sp_all = [c for c, *_ in CASES if sup[c].startswith("vertical")]
    rq = [res[c]["defl"] * 1e3 / study[c] for c in sp_all]
    w(f"- **The vertical-spring cases come closer**: their k_lin is the spring itself, the deck's static sag "
      f"under the walker is about W/(2·k_v) = {724.5 / (2 * 789e3) * 1e3:.2f}–{724.5 / (2 * 324.2e3) * 1e3:.2f} mm, "
      f"and qzs's totals are {min(rq):.2f}–{max(rq):.2f} times the study's "
      + ("(below 1 for the undamped case 4.1, whose printed 5.92 mm qzs does not reach either)."
         if res["4.1"]["defl"] * 1e3 < study["4.1"] else "."))
    w("- **The study's printed model is inconsistent** (docs/model.md §3, §5): the same sign at both ends in its "
      "Eq. 2 and the support stiffness counted twice in its Eq. 23; qzs uses the consistent form. Its walking "
      "speed, harmonic phases and end time are not stated; qzs's choices are listed at the top.")
    w("- qzs therefore reports total deflection, bending-only deflection, support stroke and acceleration side "
      "by side, so that analysts can see which one a design actually improves. Nothing here is tuned to the "
      "study's tables.")
    w("")

    if v["figs"]:
        w("## Figures")
        w("")
        for caption, path in v["figs"]:
            w(f"**{caption}**")
            w("")
            w(f"![{caption}]({path})")
            w("")
    w("## Regenerate")
    w("")
    w("    cargo build --release -p qzs-cli")
    w("    python3 scripts/study.py            # ~minutes on 2 cores; rewrites this page and docs/img/study/")
    w("")
    return "\n".join(L) + "\n"


def verdict(ok, partly=False):
    return "**supported**" if ok else ("**partly supported**" if partly else "**not supported**")


def conclusions(v, res, res20, resf, study, wide_worst, mass_ratio, d20, d20acc, dforce, me, bw):
    out = []
    n = 0

    def add(claim, ok, detail, partly=False):
        nonlocal n
        n += 1
        out.append(f"{n}. *{claim}* — {verdict(ok, partly)}. {detail}")

    T = lambda i: res[i]["defl"] * 1e3  # noqa: E731
    F = lambda i: res[i]["flex"] * 1e3  # noqa: E731
    A = lambda i: res[i]["acc"]  # noqa: E731
    S = lambda i: res[i]["stroke"] * 1e3  # noqa: E731

    pairs = [("5.4", "5.7"), ("5.5", "5.8"), ("5.6", "5.9"), ("6.2", "6.1")]
    t_ok = [T(q) < T(s) for q, s in pairs]
    f_ok = [F(q) < F(s) for q, s in pairs]
    a_ok = [A(q) < A(s) for q, s in pairs]
    add("With dashpots, analytic QZS supports (β_s = 1) reduce the mid-span deflection against vertical springs "
        "with the same k_v and λ (study: " + ", ".join(f"{q} {study[q]:.2f} vs {s} {study[s]:.2f} mm" for q, s in pairs) + ").",
        all(t_ok), "qzs total: " + ", ".join(f"{q} {T(q):.2f} vs {s} {T(s):.2f} mm" for q, s in pairs)
        + f" ({sum(t_ok)}/4 pairs lower). Bending-only: " + ", ".join(f"{F(q):.3f} vs {F(s):.3f}" for q, s in pairs)
        + f" mm ({sum(f_ok)}/4 lower). Acceleration: " + ", ".join(f"{A(q):.3f} vs {A(s):.3f}" for q, s in pairs)
        + f" m/s² ({sum(a_ok)}/4 lower). Stroke: " + ", ".join(f"{S(q):.1f} vs {S(s):.1f}" for q, s in pairs) + " mm.",
        partly=any(t_ok) or all(f_ok))
    pairs2 = [("5.1", "5.7"), ("5.2", "5.8"), ("5.3", "5.9")]
    t2 = [T(q) < T(s) for q, s in pairs2]
    f2 = [F(q) < F(s) for q, s in pairs2]
    add("With dashpots, the optimized QZS supports (β_s = 0.72–0.87) also beat the vertical springs.",
        all(t2), "qzs total: " + ", ".join(f"{q} {T(q):.2f} vs {s} {T(s):.2f} mm" for q, s in pairs2)
        + f"; bending-only: " + ", ".join(f"{F(q):.3f} vs {F(s):.3f} mm" for q, s in pairs2)
        + f" ({sum(f2)}/3 lower).", partly=any(t2) or all(f2))
    pairs3 = [("5.4", "5.1"), ("5.5", "5.2"), ("5.6", "5.3")]
    t3 = [T(a) < T(b) for a, b in pairs3]
    add("With dashpots, the analytic design (β_s = 1) deflects less than the optimized one (β_s < 1) at the "
        "same θ0 (study: 0.39–0.68 against 1.01–1.08 mm).", all(t3),
        "qzs total: " + ", ".join(f"{a} {T(a):.2f} vs {b} {T(b):.2f} mm" for a, b in pairs3) + ".", partly=any(t3))
    o4 = sorted(["4.1", "4.2", "4.3"], key=T)
    add("Without dashpots, the optimized QZS (4.3, 5.26 mm) beats vertical springs (4.1, 5.92 mm), and the "
        "analytic QZS (4.2, 6.56 mm) is worst.", o4 == ["4.3", "4.1", "4.2"],
        f"qzs total: 4.1 {T('4.1'):.2f}, 4.2 {T('4.2'):.2f}, 4.3 {T('4.3'):.2f} mm (order {' < '.join(o4)}); "
        f"bending-only: {F('4.1'):.3f}, {F('4.2'):.3f}, {F('4.3'):.3f} mm.", partly=o4[0] == "4.3")
    r1, r2 = T("4.1") / T("6.1"), T("4.2") / T("6.2")
    add("Dashpots at the supports reduce the peak deflection several-fold (4.1 → 6.1: 5.92 → 1.09 mm; "
        "4.2 → 6.2: 6.56 → 0.56 mm).", r1 > 2 and r2 > 2,
        f"qzs: 4.1 → 6.1 {T('4.1'):.2f} → {T('6.1'):.2f} mm (×{1 / r1:.2f}); 4.2 → 6.2 {T('4.2'):.2f} → "
        f"{T('6.2'):.2f} mm (×{1 / r2:.2f}); bending-only {F('4.1'):.3f} → {F('6.1'):.3f} and {F('4.2'):.3f} → "
        f"{F('6.2'):.3f} mm.", partly=r1 > 1.2 or r2 > 1.2)
    sp = [c for c in ["5.7", "5.8", "5.9", "6.1"]]
    add("The optimized vertical springs of Table 8 (k_v 789 kN/m, λ 265 kN·s/m, 0.95 mm) deflect less than "
        "the other spring cases with dashpots (1.09–1.34 mm).", all(T("8.1") < T(c) for c in sp),
        f"qzs total: 8.1 {T('8.1'):.2f} mm against " + ", ".join(f"{c} {T(c):.2f}" for c in sp) + " mm.")
    dev = max(abs(rq - rs) / rs for (rs, rq, _rf) in mass_ratio.values())
    add("The peak deflection grows about in proportion to the pedestrian mass (Table 7: ratios 0.74 and 1.22 "
        "for 55 and 90 kg).", dev < 0.1,
        "qzs ratios of total deflection to the 73.85 kg value: " + ", ".join(
            f"{rid} {m:g} kg {rq:.3f} (study {rs:.3f})" for (rid, m), (rs, rq, _rf) in mass_ratio.items() if m != 73.85)
        + f"; largest relative difference from the study's ratio {100 * dev:.1f} %. The bending-only deflection "
        "scales with the mass for every row ("
        + ", ".join(f"{rf:.3f}" for (rid, m), (_rs, _rq, rf) in mass_ratio.items() if m != 73.85)
        + "); the total of the near-QZS case 5.4 grows less than in proportion, because its hardening "
        "support stiffens as the walker's weight pushes it down.", partly=dev < 0.25)
    add("A moving force gives practically the same response as the moving mass (Fig. 13).", max(dforce) < 2.0,
        f"largest difference over the cases (walking band, total or bending-only): {max(dforce):.2f} %.",
        partly=max(dforce) < 10.0)
    add("4 modes and 20 modes are indistinguishable (Fig. 15).", max(d20) < 1.0,
        f"largest difference of the worst total deflection over the cases: {max(d20):.2f} % (docs/model.md asks ≤ 1 %); "
        f"the peak acceleration differs by up to {max(d20acc):.1f} % (the walker's step arrival excites the higher "
        "modes, docs/model.md §6).")
    f = me["frequencies_hz"]
    add("At θ0 = 30°, f1 and f2 reach zero together at k_h = k_h,QZSS = 1220 kN/m (Fig. 6).",
        abs(f[0]) < 1e-6 and abs(f[1]) < 1e-6,
        f"qzs modes with k_v = k_v*, β_s = 1: f1 = {f[0]:.2e} Hz, f2 = {f[1]:.2e} Hz, f3 = {f[2]:.3f} Hz.")
    dash = ["5.1", "5.2", "5.3", "5.4", "5.5", "5.6", "5.7", "5.8", "5.9", "6.1", "6.2", "8.1"]
    lo, hi = min(T(c) for c in dash), max(T(c) for c in dash)
    add("With dashpots, all designs keep the mid-span deflection at 0.4–1.3 mm.", hi < 1.5,
        f"qzs total {lo:.2f}–{hi:.2f} mm; only the bending-only deflection "
        f"({min(F(c) for c in dash):.3f}–{max(F(c) for c in dash):.3f} mm) is of the study's size.")
    best_study = min(T(c) for c in ["5.1", "5.2", "5.3"])
    add("The design search (differential evolution, 50 × 50) finds QZS designs with β_s < 1 at about 1 mm "
        "(cases 5.1–5.3).", bw["defl"] * 1e3 < 1.5 and v["best"]["derived"]["beta_s"] < 0.99,
        f"qzs's search (same objective, bounds and budget{' — reduced under --quick' if v['args'].quick else ''}) "
        f"ends at θ0 = {v['best']['variables']['theta0_deg']:.2f}°, β_s = {v['best']['derived']['beta_s']:.3f}, "
        f"λ = {v['best']['variables']['lambda_n_s_per_m']:.0f} N·s/m with a worst total of {bw['defl'] * 1e3:.2f} mm "
        f"(the study's optimized cases give {best_study:.2f} mm and more in qzs)"
        + (f"; the optimum sits at the stiff end of the window (β_s = {v['best']['derived']['beta_s']:.3f}, "
           "the least quasi-zero-stiff admissible support)" if v["best"]["derived"]["beta_s"] < 0.71 else "")
        + (f", with λ at {100 * v['best']['variables']['lambda_n_s_per_m'] / 5e4:.0f} % of its upper bound"
           if v["best"]["variables"]["lambda_n_s_per_m"] > 0.9 * 5e4 else "")
        + f", and it still deflects more than the vertical springs of case 8.1 ({T('8.1'):.2f} mm).",
        partly=bw["defl"] * 1e3 <= best_study)
    return out


if __name__ == "__main__":
    main()
