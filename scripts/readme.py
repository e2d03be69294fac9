#!/usr/bin/env python3
"""Regenerates the generated blocks of README.md and docs/results.md (scripts/readme.sh).

A generated block sits between `<!-- gen:NAME -->` and `<!-- /gen:NAME -->`; its text is what
the block's generator below prints, from the release binaries and the shipped files. With
`--check` nothing is written: the script exits 1 and names every block whose text differs from
what the code produces now (a figure changed by hand, or code that no longer gives it).

Figures from runs too long for this script (the hour-long soak, training wall times,
benchmarks on an idle machine) sit between `<!-- measured:NAME (how) -->` and
`<!-- /measured:NAME -->`: they are listed as not rerun, never rewritten.
"""
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CCDRL = os.environ.get("CCDRL_BIN") or os.path.join(ROOT, "target", "release", "ccdrl")
FILES = ["README.md", "docs/results.md"]
MISSIONS = ["paper_asym", "paper_sym", "interior_asym", "morph_sweep"]
TMP = tempfile.mkdtemp(prefix="ccdrl-readme-")


def run(*args):
    """stdout of `ccdrl ARGS` run from the repository root (stderr is progress, dropped)."""
    r = subprocess.run([CCDRL, *args], cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"readme: `ccdrl {' '.join(args)}` failed ({r.returncode}):\n{r.stderr}")
    return r.stdout


def table_only(text):
    """The markdown table lines of a command's output."""
    return "\n".join(l for l in text.splitlines() if l.startswith("|"))


_compare = {}


def compare_json(m):
    if m not in _compare:
        out = os.path.join(TMP, "cmp_" + m)
        _compare[m] = json.loads(run("fly", f"config/missions/{m}.toml", "--compare", "--json", "--out", out))
    return _compare[m]


_table = {}


def compare_table(m):
    if m not in _table:
        _table[m] = _compare_table(m)
    return _table[m]


def _compare_table(m):
    return table_only(run("fly", f"config/missions/{m}.toml", "--compare", "--out", os.path.join(TMP, "cmpt_" + m)))


def table4():
    rows = [
        "| mode | L1 L2 L3 L4 (m) | nominal reward | crashes in 20 random starts | mean random-start reward | PID reward |",
        "|---|---|---|---|---|---|",
    ]
    for k in range(1, 17):
        d = json.loads(run("eval", "--policy", f"config/policies/mode{k:02d}.safetensors", "--json"))
        r = d["random_starts"]
        arms = " ".join("%.2f" % a for a in d["arms"])
        rows.append("| %d | %s | %.2f | %d | %.2f | %.2f |" % (
            d["mode"], arms, d["nominal_reward"], r["crashes"], r["mean_reward"], d["pid_nominal_reward"]))
    return "\n".join(rows)


def sweep(name, *flags):
    out = os.path.join(TMP, name + "".join(flags).replace("-", "_"))
    run("scenarios", "run", f"config/scenarios/{name}.toml", "--jobs", "2", "--out", out, *flags)
    return out


def robustness_summary():
    with open(os.path.join(sweep("robustness"), "summary.md")) as f:
        return f.read().strip()


def recovery_table():
    with open(os.path.join(sweep("recovery"), "table.md")) as f:
        return table_only(f.read())


def rows_of(m):
    """controller -> flight metrics of `fly --compare --json` on mission m."""
    return compare_json(m)


def compare_order(m):
    """The controllers in `--compare`'s table order."""
    return [l.split("|")[1].strip() for l in compare_table(m).splitlines()[2:]]


def headline():
    """The README's headline: every compared controller on the four missions."""
    per = {m: rows_of(m) for m in MISSIONS}
    names = compare_order(MISSIONS[0])
    lines = ["| controller | " + " | ".join(MISSIONS) + " |", "|---|" + "---|" * len(MISSIONS)]
    for c in names:
        cells = []
        for m in MISSIONS:
            r = per[m][c]
            cell = "%.2f" % r["reward"]
            if r.get("crashed"):
                cell += ", crashed"
            if m.startswith("paper"):
                cell += ", %d/4 passes, %d coll." % (r["channel_passes"], r["collisions"])
            cells.append(cell)
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def flights(name, *flags):
    with open(os.path.join(sweep(name, *flags), "flights.jsonl")) as f:
        return [json.loads(l) for l in f if l.strip()]


def cell_figure(lines):
    """mean (min) reward, passes and contacts of a cell's flights, and what went wrong."""
    rw = [l["report"]["reward"] for l in lines]
    text = "%.2f" % (sum(rw) / len(rw))
    if len(rw) > 1:
        text += " (min %.2f)" % min(rw)
    passes = min(l["report"]["channel_passes"] for l in lines)
    coll = sum(l["report"]["collisions"] for l in lines)
    text += ", %d passes, %d coll." % (passes, coll)
    crashed = sum(1 for l in lines if l["report"]["crashed"])
    aborted = sum(1 for l in lines if any("abort" in e for e in l.get("events", [])))
    if crashed:
        text += ", %d crashed" % crashed
    if aborted:
        text += ", %d aborted" % aborted
    return text


def compensation():
    """cc-DRL on paper_asym in the robustness sweep, without and with the compensation."""
    pick = lambda ls: [l for l in ls if l["mission"] == "paper_asym" and l["controller"] == "ccdrl"]
    raw, comp = pick(flights("robustness", "--no-compensation")), pick(flights("robustness"))
    cells = list(dict.fromkeys(l["cell"] for l in comp))
    lines = ["| cell (cc-DRL, paper_asym) | without (`--no-compensation`) | with (default) |", "|---|---|---|"]
    for c in cells:
        a = [l for l in raw if l["cell"] == c]
        b = [l for l in comp if l["cell"] == c]
        lines.append(f"| {c} | {cell_figure(a)} | {cell_figure(b)} |")
    return "\n".join(lines)


def learned_vs_classical():
    """Per robustness cell (both missions, all seeds): cc-DRL against the tuned classical
    controllers (the cascade and the geometric one), and against the better of the two."""
    ls = flights("robustness")
    a = "ccdrl"
    rivals = ["cascade@config/gains/cascade.toml", "geometric@config/gains/geometric.toml"]
    cells = list(dict.fromkeys(l["cell"] for l in ls))
    head = " | ".join(f"`{b}`" for b in rivals)
    lines = [f"| cell | `{a}` | {head} | cc-DRL minus the better classical |",
             "|---|---|" + "---|" * len(rivals) + "---|"]
    for c in cells:
        def fig(name):
            rs = [l["report"] for l in ls if l["cell"] == c and l["controller"] == name]
            return sum(r["reward"] for r in rs) / len(rs), sum(r["collisions"] for r in rs)
        ma, ca = fig(a)
        figs = [fig(b) for b in rivals]
        best = max(m for m, _ in figs)
        verdict = "cc-DRL wins" if ma > best else "cc-DRL loses"
        cols = " | ".join(f"{m:.2f}, {k}" for m, k in figs)
        lines.append(f"| {c} | {ma:.2f}, {ca} | {cols} | {ma - best:+.2f} ({verdict}) |")
    return "\n".join(lines)


def sensing(name="sensing"):
    """Issue 21's bar (config/scenarios/sensing.toml; gusts_ff.toml likewise): per cell, each
    controller's mean reward, wall contacts over the seeds and fewest passes, and whether cc-DRL
    meets the bar there (0 crashes, 0 contacts, 4 of 4 passes, reward >= 180.0 on every flight)."""
    ls = flights(name)
    names = list(dict.fromkeys(l["controller"] for l in ls))
    cells = list(dict.fromkeys(l["cell"] for l in ls))
    short = lambda n: n.split("@")[0] + (", tuned" if "@config/gains/" in n else "") + (
        ", " + n.rsplit("/", 1)[1] + " set" if "@config/policies/" in n else "")
    lines = ["| cell | " + " | ".join(f"`{short(n)}`" for n in names) + " | cc-DRL meets the bar |",
             "|---|" + "---|" * len(names) + "---|"]
    for c in cells:
        cols = []
        for n in names:
            rs = [l["report"] for l in ls if l["cell"] == c and l["controller"] == n]
            mean = sum(r["reward"] for r in rs) / len(rs)
            coll = sum(r["collisions"] for r in rs)
            passes = min(r["channel_passes"] for r in rs)
            cols.append(f"{mean:.2f}, {coll} coll., {passes}/4" + (", crashed" if any(r["crashed"] for r in rs) else ""))
        mine = [l["report"] for l in ls if l["cell"] == c and l["controller"] == "ccdrl"]
        ok = all(not r["crashed"] and r["collisions"] == 0 and r["channel_passes"] == 4 and r["reward"] >= 180.0
                 for r in mine)
        lines.append(f"| {c} | " + " | ".join(cols) + f" | {'yes' if ok else '**no**'} |")
    return "\n".join(lines)


GENERATORS = {
    "sensing": sensing,
    "gusts_ff": lambda: sensing("gusts_ff"),
    "learned_vs_classical": learned_vs_classical,
    "compensation": compensation,
    "headline": headline,
    "table4": table4,
    "robustness": robustness_summary,
    "recovery": recovery_table,
}
for _m in MISSIONS:
    GENERATORS["compare_" + _m] = (lambda m: lambda: compare_table(m))(_m)

BLOCK = re.compile(r"(<!-- gen:([a-z0-9_]+) -->\n)(.*?)(<!-- /gen:\2 -->)", re.S)
MEASURED = re.compile(r"<!-- measured:([a-z0-9_]+) \((.*?)\) -->")


def main():
    args = sys.argv[1:]
    check = "--check" in args
    # --docs DIR: read (and write) README.md and docs/results.md under DIR instead of the
    # repository (the test of the check uses a copy); the commands still run in the repository.
    docs = args[args.index("--docs") + 1] if "--docs" in args else ROOT
    if not os.access(CCDRL, os.X_OK):
        sys.exit(f"readme: {CCDRL} missing: run `cargo build --release` first")
    stale, seen = [], set()
    for rel in FILES:
        path = os.path.join(docs, rel)
        if not os.path.exists(path):
            continue
        with open(path) as f:
            text = f.read()

        def regen(mo):
            name = mo.group(2)
            if name not in GENERATORS:
                sys.exit(f"readme: {rel}: block `{name}` has no generator (known: {', '.join(sorted(GENERATORS))})")
            seen.add(name)
            new = GENERATORS[name]().rstrip("\n") + "\n"
            if new != mo.group(3):
                stale.append(f"{rel}: {name}")
            return mo.group(1) + new + mo.group(4)

        out = BLOCK.sub(regen, text)
        for mo in MEASURED.finditer(text):
            print(f"readme: {rel}: `{mo.group(1)}` is measured by hand, not rerun ({mo.group(2)})")
        if not check and out != text:
            with open(path, "w") as f:
                f.write(out)
    for name in sorted(set(GENERATORS) - seen):
        print(f"readme: generator `{name}` has no block in {', '.join(FILES)}")
    if check and stale:
        print("readme: these blocks differ from what the code produces now:")
        for s in stale:
            print("  " + s)
        sys.exit(1)
    print(("readme: checked" if check else "readme: regenerated") + f" {len(seen)} blocks" +
          (f", {len(stale)} changed" if not check else ", all current"))


if __name__ == "__main__":
    main()
