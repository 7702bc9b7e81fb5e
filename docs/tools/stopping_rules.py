# Replays early-stopping rules on the training histories of campaign ledgers:
#   python3 docs/tools/stopping_rules.py runs/stopping/ledger.sqlite runs/patience/ledger.sqlite
#   python3 docs/tools/stopping_rules.py LEDGER... --rules 20:15,12:8,10:5 [--defaults 20:15:100]
# Every trainer result holds its validation target accuracy per epoch
# (train.history), so the epoch a shorter rule (min_epochs:patience) would
# stop at, and the weights it would keep (the best epoch so far, as
# sps/trainer.cc keeps them), follow from the history of a run made under a
# longer rule. A rule is judged only on runs whose history reaches the epoch it
# stops at. Prints one line per run, then per rule: the runs it could judge,
# how many keep the same best epoch as the run itself, the mean epochs run
# and the validation accuracy lost against the run's own best. A job
# descriptor holds only the settings its campaign file wrote, so a run whose
# file left the rule out ran under the trainer's defaults of its build:
# --defaults MIN:PATIENCE:MAX names them (default 20:8:100, the defaults
# since 2026-12-20; 20:15:100 before).
import json, sqlite3, statistics as st, sys


def fail(message):
    """Bad input: the message on stderr, exit code 2."""
    print(message, file=sys.stderr)
    sys.exit(2)


args = sys.argv[1:]
rules = [(20, 15), (20, 8), (12, 8), (10, 5)]
if "--rules" in args:
    i = args.index("--rules")
    if i + 1 >= len(args):
        fail("stopping_rules.py: --rules needs MIN:PATIENCE[,MIN:PATIENCE...]")
    try:
        rules = [tuple(int(x) for x in r.split(":")) for r in args[i + 1].split(",")]
        if any(len(r) != 2 or r[0] < 1 or r[1] < 1 for r in rules):
            raise ValueError
    except ValueError:
        fail("stopping_rules.py: --rules: expected MIN:PATIENCE pairs of positive integers, "
                 "got '%s'" % args[i + 1])
    del args[i:i + 2]
defaults = (20, 8, 100)
if "--defaults" in args:
    i = args.index("--defaults")
    try:
        defaults = tuple(int(x) for x in args[i + 1].split(":"))
        if len(defaults) != 3 or min(defaults) < 1:
            raise ValueError
    except (ValueError, IndexError):
        fail("stopping_rules.py: --defaults: expected MIN:PATIENCE:MAX, positive integers")
    del args[i:i + 2]
if not args:
    fail("usage: stopping_rules.py LEDGER... [--rules MIN:PATIENCE,...] "
             "[--defaults MIN:PATIENCE:MAX]")


def replay(accs, min_epochs, patience, max_epochs):
    """(epochs run, best epoch, best accuracy) under the rule, or None if the
    history ends before the rule would stop."""
    best, best_epoch = -1.0, 0
    for e, a in enumerate(accs, 1):
        if a > best:  # strictly better, as the trainer
            best, best_epoch = a, e
        if e >= max_epochs or (e >= min_epochs and e - best_epoch >= patience):
            return e, best_epoch, best
    return None


runs = []
for path in args:
    try:
        db = sqlite3.connect("file:%s?mode=ro" % path, uri=True)
        rows = db.execute(
            "select j.descriptor, r.payload from results r join jobs j on j.id = r.job").fetchall()
    except sqlite3.Error as e:
        fail("stopping_rules.py: %s: not a campaign ledger (%s)" % (path, e))
    for d, p in rows:
        d, p = json.loads(d), json.loads(p)
        if d.get("kind") != "train" or "history" not in p.get("train", {}):
            continue
        t = p["train"]
        tr = d.get("training", {})
        runs.append(dict(
            ledger=path, maps=d["maps"], arch=d["arch"], lr=d["lr"], seed=d["seed"],
            max_epochs=tr.get("max_epochs", defaults[2]), min_epochs=tr.get("min_epochs", defaults[0]),
            patience=tr.get("patience", defaults[1]), epochs=t["epochs_run"], best_epoch=t["best_epoch"],
            best=t["best_val_target_accuracy"],
            accs=[h["val_target_accuracy"] for h in t["history"]]))
if not runs:
    fail("stopping_rules.py: no trainer result with a history in " + " ".join(args))

print("| ledger | maps | arch | lr | seed | rule run | epochs | best epoch (val.) | "
      + " | ".join("%d:%d stops, keeps" % r for r in rules) + " |")
print("|---" * (9 + len(rules)) + "|")
for r in sorted(runs, key=lambda r: (r["ledger"], r["maps"], r["arch"], r["lr"], r["seed"])):
    cells = []
    for m, pat in rules:
        x = replay(r["accs"], m, pat, r["max_epochs"])
        cells.append("—" if x is None else "%d, %d" % (x[0], x[1]))
    print("| %s | %d | %s | %g | %d | %d:%d | %d | %d (%.3f) | %s |" % (
        r["ledger"], r["maps"], r["arch"], r["lr"], r["seed"], r["min_epochs"], r["patience"],
        r["epochs"], r["best_epoch"], r["best"], " | ".join(cells)))
print()
print("| rule min:patience | runs judged | same best epoch | mean epochs run | mean val. accuracy lost (max) |")
print("|---|---|---|---|---|")
for m, pat in rules:
    judged = []
    for r in runs:
        x = replay(r["accs"], m, pat, r["max_epochs"])
        if x is not None:
            judged.append((x, r))
    if not judged:
        print("| %d:%d | 0 | | | |" % (m, pat))
        continue
    same = sum(1 for x, r in judged if x[1] == r["best_epoch"])
    lost = [r["best"] - x[2] for x, r in judged]
    print("| %d:%d | %d of %d | %d | %.1f | %.4f (%.4f) |" % (
        m, pat, len(judged), len(runs), same, st.mean(x[0] for x, r in judged), st.mean(lost),
        max(lost)))
