# The fidelity tables of docs/fidelity.md from a campaign ledger:
#   python3 docs/tools/fidelity_tables.py runs/fidelity/ledger.sqlite
#   python3 docs/tools/fidelity_tables.py runs/window/ledger.sqlite --compare window 10 5
# global and per-phase accuracy, bounds, and paired differences by seed between
# two values of one trainer job key (default: arch bel against nobel).
import json, sqlite3, statistics as st, sys, math
args = sys.argv[1:]
key, arm_a, arm_b = "arch", "bel", "nobel"
if "--compare" in args:
    i = args.index("--compare")
    if len(args) < i + 4:
        sys.exit("fidelity_tables.py: --compare needs KEY A B (e.g. --compare window 10 5)")
    key, arm_a, arm_b = args[i + 1:i + 4]
    del args[i:i + 4]
if len(args) != 1:
    sys.exit("usage: fidelity_tables.py LEDGER [--compare KEY A B]")
db = sqlite3.connect(args[0])
rows = db.execute("select j.descriptor, r.payload from results r join jobs j on j.id = r.job").fetchall()
runs = []
for d, p in rows:
    d = json.loads(d); p = json.loads(p)
    if d.get("kind") != "train": continue
    m = p["metrics"]
    runs.append(dict(maps=d["maps"], arm=str(d.get(key)), seed=d["seed"], m=m, t=p["train"]))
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
    a_, b_ = f"{key}={arm_a}" if key != "arch" else arm_a, f"{key}={arm_b}" if key != "arch" else arm_b
    print(f"| condition | phase | {a_} mean ± sd (n) | {b_} mean ± sd (n) | {a_} − {b_} (paired) | p (paired t) | bound | agnostic | ceiling |")
    print("|---|---|---|---|---|---|---|---|---|")
    for cond, phase in conds:
        line = []
        vals = {}
        for arch in (arm_a, arm_b):
            v = {r["seed"]: acc(r, cond, phase) for r in runs if r["maps"] == maps and r["arm"] == arch}
            v = {k: x for k, x in v.items() if x is not None}
            vals[arch] = v
            xs = list(v.values())
            line.append(f"{st.mean(xs):.1f} ± {st.stdev(xs):.1f} ({len(xs)})" if len(xs) > 1 else "-")
        common = sorted(set(vals[arm_a]) & set(vals[arm_b]))
        if len(common) > 1:
            diffs = [vals[arm_a][s] - vals[arm_b][s] for s in common]
            md, sd = st.mean(diffs), st.stdev(diffs)
            t = md / (sd / math.sqrt(len(diffs))) if sd > 0 else 0
            p = pval_t(abs(t), len(diffs) - 1)
            line += [f"{md:+.2f} ± {sd:.2f}", f"{p:.3f}"]
        else:
            line += ["-", "-"]
        for k in ("bound", "bound_agnostic", "ceiling"):
            means = []
            for arch in (arm_a, arm_b):
                xs = [acc(r, cond, phase, k) for r in runs if r["maps"] == maps and r["arm"] == arch]
                xs = [x for x in xs if x is not None]
                means.append(f"{st.mean(xs):.1f}" if xs else "-")
            # one number when both arms see the same bound (bel/nobel), "A / B" when not (window)
            line.append(means[0] if means[0] == means[1] else " / ".join(means))
        print(f"| {cond} | {phase or 'all'} | " + " | ".join(line) + " |")
    ep = [r["t"]["epochs_run"] for r in runs if r["maps"] == maps]
    be = [r["t"]["best_epoch"] for r in runs if r["maps"] == maps]
    act = [100 * r["m"]["next_action_accuracy"] for r in runs if r["maps"] == maps]
    print(f"\nruns {len(ep)}; epochs run {min(ep)}–{max(ep)} (mean {st.mean(ep):.1f}); best epoch {min(be)}–{max(be)} (mean {st.mean(be):.1f}); next action {st.mean(act):.1f}%\n")
