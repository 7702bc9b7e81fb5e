# The fidelity tables of docs/fidelity.md from a campaign ledger:
#   python3 docs/tools/fidelity_tables.py runs/fidelity/ledger.sqlite
# global and per-phase accuracy, bounds, and bel-nobel paired differences.
import json, sqlite3, statistics as st, sys, math
db = sqlite3.connect(sys.argv[1])
rows = db.execute("select j.descriptor, r.payload from results r join jobs j on j.id = r.job").fetchall()
runs = []
for d, p in rows:
    d = json.loads(d); p = json.loads(p)
    if d.get("kind") != "train": continue
    m = p["metrics"]
    runs.append(dict(maps=d["maps"], arch=d["arch"], seed=d["seed"], m=m, t=p["train"]))
def acc(r, cond, phase=None, key="target_accuracy"):
    c = r["m"]["conditions"].get(cond)
    if c is None: return None
    e = c if phase is None else c["phases"].get(phase)
    return None if e is None or e.get(key) is None else 100 * e[key]
conds = [("global", None), ("global", "unseen"), ("global", "sighting"), ("global", "later"), ("global", "final"),
         ("hidden", None), ("hidden-history", None), ("neglected-1-seen", None), ("neglected-3-seen", None), ("neglected-1-unseen", None), ("neglected-3-unseen", None),
         ("viewed-1-unseen", None), ("aligned-1-seen", None), ("aligned-1-unseen", None), ("aligned-3-unseen", None)]
def pval_t(t, df):
    # two-sided p of Student's t: the regularised incomplete beta I_x(df/2, 1/2), integrated numerically
    x = df / (df + t * t)
    # integrate beta density
    import math
    a, b = df / 2, 0.5
    n = 20000
    s = 0.0
    for i in range(1, n):
        u = x * i / n
        s += u ** (a - 1) * (1 - u) ** (b - 1)
    s *= x / n
    B = math.gamma(a) * math.gamma(b) / math.gamma(a + b)
    return min(1.0, s / B)
for maps in sorted({r["maps"] for r in runs}):
    print(f"## maps {maps}")
    print("| condition | phase | bel mean ± sd (n) | nobel mean ± sd (n) | bel − nobel (paired) | p (paired t) | bound | agnostic | ceiling |")
    print("|---|---|---|---|---|---|---|---|---|")
    for cond, phase in conds:
        line = []
        vals = {}
        for arch in ("bel", "nobel"):
            v = {r["seed"]: acc(r, cond, phase) for r in runs if r["maps"] == maps and r["arch"] == arch}
            v = {k: x for k, x in v.items() if x is not None}
            vals[arch] = v
            xs = list(v.values())
            line.append(f"{st.mean(xs):.1f} ± {st.stdev(xs):.1f} ({len(xs)})" if len(xs) > 1 else "-")
        common = sorted(set(vals["bel"]) & set(vals["nobel"]))
        if len(common) > 1:
            diffs = [vals["bel"][s] - vals["nobel"][s] for s in common]
            md, sd = st.mean(diffs), st.stdev(diffs)
            t = md / (sd / math.sqrt(len(diffs))) if sd > 0 else 0
            p = pval_t(abs(t), len(diffs) - 1)
            line += [f"{md:+.2f} ± {sd:.2f}", f"{p:.3f}"]
        else:
            line += ["-", "-"]
        for k in ("bound", "bound_agnostic", "ceiling"):
            xs = [acc(r, cond, phase, k) for r in runs if r["maps"] == maps]
            xs = [x for x in xs if x is not None]
            line.append(f"{st.mean(xs):.1f}" if xs else "-")
        print(f"| {cond} | {phase or 'all'} | " + " | ".join(line) + " |")
    ep = [r["t"]["epochs_run"] for r in runs if r["maps"] == maps]
    be = [r["t"]["best_epoch"] for r in runs if r["maps"] == maps]
    act = [100 * r["m"]["next_action_accuracy"] for r in runs if r["maps"] == maps]
    print(f"\nruns {len(ep)}; epochs run {min(ep)}–{max(ep)} (mean {st.mean(ep):.1f}); best epoch {min(be)}–{max(be)} (mean {st.mean(be):.1f}); next action {st.mean(act):.1f}%\n")
