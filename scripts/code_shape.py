#!/usr/bin/env python3
"""The shape of the Rust code: function lengths, file lengths and import cycles.

Reads every `.rs` file below each crate's `src/` (the workspace's three: `src/`, `sitl/src/`,
`mav/src/`) as text, with comments, strings and char literals blanked out first, and reports:

- every non-test function longer than `--max-fn` lines (80), counted from the line holding
  `fn` to the line of its closing brace. Test code is left out: an item under `#[cfg(test)]`
  (or `#[cfg(all(test, ..))]`), a `#[test]` function, and a whole file declared as a
  `#[cfg(test)]` module (e.g. `service/config_tests.rs`);
- every file longer than `--max-file` lines (400), test files included;
- every module declared in a crate's `lib.rs` that its `//!` module map does not name (as
  [`name`] or [`name`](..));
- every import cycle between sibling modules of a crate (modules under the same parent, a file
  module standing for everything below it): `a` uses `b` when code of `a` outside its test items
  names a path (`use` or inline, through `crate::`, `super::` or `self::`) that resolves into
  `b`. A child using its parent, or a parent its child, is not an edge.

Exits 1 when anything is over a limit or a cycle exists (0 otherwise), so it can gate CI.

    python3 scripts/code_shape.py            # the whole report
    python3 scripts/code_shape.py --all-fns  # also list every function over 60 lines
"""

import argparse
import os
import re
import sys

CRATES = [("ccdrl", "src"), ("ccdrl_sitl", "sitl/src"), ("ccdrl_mav", "mav/src")]


def blank(text):
    """The text with comments, string and char literals replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif (m := re.match(r'b?r(#*)"', text[i:i + 260])) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            close = '"' + m.group(1)
            j = text.find(close, i + m.end())
            j = n if j < 0 else j + len(close)
            out.append('""' + re.sub(r"[^\n]", " ", text[i + 2:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            j += 1
            out.append('"' + re.sub(r"[^\n]", " ", text[i + 1:j - 1]) + '"')
            i = j
        elif c == "'":
            m = re.match(r"'(\\u\{[0-9a-fA-F]+\}|\\x[0-9a-fA-F]{2}|\\.|[^\\'\n])'", text[i:i + 12])
            if m:
                out.append("' '" + " " * (m.end() - 3))
                i += m.end()
            else:
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def match_brace(code, open_at):
    """The index of the `}` closing the `{` at `open_at`."""
    depth = 0
    for j in range(open_at, len(code)):
        if code[j] == "{":
            depth += 1
        elif code[j] == "}":
            depth -= 1
            if depth == 0:
                return j
    return len(code) - 1


def item_end(code, start):
    """The end of the item starting at `start`: its `;` or the brace closing its body."""
    depth = 0
    for j in range(start, len(code)):
        ch = code[j]
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        elif ch == ";" and depth == 0:
            return j
        elif ch == "{" and depth == 0:
            return match_brace(code, j)
    return len(code) - 1


TEST_ATTR = re.compile(r"#\[\s*(cfg\s*\(\s*(all\s*\(\s*)?test\b[^\]]*\)|test)\s*\]")
ATTR = re.compile(r"\s*#\[[^\]]*\]|\s*#!\[[^\]]*\]")


def strip_tests(code):
    """The code with each test item (under `#[cfg(test)]` or `#[test]`) blanked out."""
    spans = []
    for m in TEST_ATTR.finditer(code):
        if any(a <= m.start() <= b for a, b in spans):
            continue
        j = m.end()
        while (a := ATTR.match(code, j)):
            j = a.end()
        spans.append((m.start(), item_end(code, j)))
    out = list(code)
    for a, b in spans:
        for k in range(a, b + 1):
            if out[k] != "\n":
                out[k] = " "
    return "".join(out)


MOD_DECL = re.compile(r"((?:#\[[^\]]*\]\s*)*)(?:pub(?:\s*\([^)]*\))?\s+)?mod\s+(\w+)\s*([;{])")


class Module:
    def __init__(self, path, file, is_test):
        self.path = path  # tuple of names below the crate root
        self.file = file  # the file holding its body
        self.is_test = is_test


def walk(crate_dir, root_file):
    """Every module of the crate from `root_file`: {path tuple: Module}, file modules and inline."""
    mods = {}

    def visit(path, file, is_test, dir_for_children):
        mods[path] = Module(path, file, is_test)
        code = blank(open(file, encoding="utf-8").read())
        for m in MOD_DECL.finditer(code):
            attrs, name, kind = m.group(1), m.group(2), m.group(3)
            child_test = is_test or bool(TEST_ATTR.search(attrs))
            if kind == "{":
                mods[path + (name,)] = Module(path + (name,), file, child_test)
                continue
            pm = re.search(r'#\[\s*path\s*=\s*"', attrs)
            if pm:
                raw = open(file, encoding="utf-8").read()
                pv = re.search(r'#\[\s*path\s*=\s*"([^"]+)"\s*\]\s*(?:#\[[^\]]*\]\s*)*(?:pub(?:\s*\([^)]*\))?\s+)?mod\s+' + name + r"\b", raw)
                child = os.path.join(os.path.dirname(file), pv.group(1))
            else:
                a = os.path.join(dir_for_children, name + ".rs")
                b = os.path.join(dir_for_children, name, "mod.rs")
                child = a if os.path.exists(a) else b
            if not os.path.exists(child):
                continue
            sub = os.path.join(dir_for_children, name) if not child.endswith("mod.rs") else os.path.dirname(child)
            visit(path + (name,), child, child_test, sub)

    visit((), root_file, False, crate_dir)
    return mods


FN = re.compile(r"\bfn\s+(\w+)")


def functions(code):
    """(name, first line, last line) of each function with a body in `code`."""
    out = []
    for m in FN.finditer(code):
        j = m.end()
        depth = 0
        while j < len(code):
            ch = code[j]
            if ch in "(<[":
                depth += 1
            elif ch in ")>]" and not (ch == ">" and code[j - 1] == "-"):
                depth -= 1
            elif ch == ";" and depth <= 0:
                j = -1
                break
            elif ch == "{" and depth <= 0:
                break
            j += 1
        if j < 0 or j >= len(code):
            continue
        end = match_brace(code, j)
        out.append((m.group(1), code.count("\n", 0, m.start()) + 1, code.count("\n", 0, end) + 1))
    return out


USE = re.compile(r"\buse\s+([^;]+);")
INLINE = re.compile(r"\b((?:crate|super|self)(?:\s*::\s*\w+)+)")


def expand(tree):
    """The full paths of one `use` tree: `a::{b, c::d}` -> [a::b, a::c::d]."""
    tree = re.sub(r"\s+", "", tree)
    tree = re.sub(r"\bas\w+", "", tree)
    res = []

    def go(prefix, t):
        i = t.find("{")
        if i < 0:
            for part in split_top(t):
                res.append(prefix + part)
            return
        head, body = t[:i], t[i + 1:t.rfind("}")]
        for part in split_top(body):
            go(prefix + head, part)

    def split_top(t):
        parts, depth, cur = [], 0, ""
        for ch in t:
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            if ch == "," and depth == 0:
                parts.append(cur)
                cur = ""
            else:
                cur += ch
        if cur:
            parts.append(cur)
        return parts

    go("", tree)
    return res


def resolve(segments, here, mods, crate_name):
    """The module path that `segments` (as written in module `here`) lands in, or None."""
    if not segments:
        return None
    if segments[0] in ("crate", crate_name):
        base, rest = (), segments[1:]
    elif segments[0] in ("super", "self"):
        base = here
        rest = list(segments)
        while rest and rest[0] in ("super", "self"):
            if rest[0] == "super":
                base = base[:-1]
            rest = rest[1:]
    else:
        return None
    path = base
    for s in rest:
        if path + (s,) in mods:
            path = path + (s,)
        else:
            break
    return path


def cycles(edges):
    """The strongly connected components with more than one node (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]
    nodes = set(edges) | {b for bs in edges.values() for b in bs}

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(nodes):
        if v not in index:
            strong(v)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-fn", type=int, default=80)
    ap.add_argument("--max-file", type=int, default=400)
    ap.add_argument("--all-fns", action="store_true", help="also list functions over 60 lines")
    ap.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    args = ap.parse_args()
    os.chdir(args.root)
    bad = 0
    for crate, src in CRATES:
        mods = walk(src, os.path.join(src, "lib.rs"))
        files = {}
        for m in sorted(mods.values(), key=lambda m: len(m.path)):
            files.setdefault(m.file, m)
        test_files = {f for f, m in files.items() if m.is_test}
        all_rs = sorted(os.path.join(d, f) for d, _, fs in os.walk(src) for f in fs if f.endswith(".rs"))
        bins = [f for f in all_rs if f not in files]
        fn_count, long_fns, long_files = 0, [], []
        edges = {}
        for f in all_rs:
            raw = open(f, encoding="utf-8").read()
            lines = raw.count("\n") + (0 if raw.endswith("\n") else 1)
            if lines > args.max_file:
                long_files.append((lines, f))
            if f in test_files:
                continue
            code = strip_tests(blank(raw))
            for name, a, b in functions(code):
                fn_count += 1
                n = b - a + 1
                if n > args.max_fn or (args.all_fns and n > 60):
                    long_fns.append((n, f"{f}:{a}", name))
            if f not in files:
                continue
            here = files[f].path
            refs = [p for u in USE.findall(code) for p in expand(u)]
            refs += [re.sub(r"\s+", "", p) for p in INLINE.findall(code)]
            for r in refs:
                segs = [s for s in r.split("::") if s]
                to = resolve(segs, here, mods, crate)
                if to is None:
                    continue
                k = 0
                while k < min(len(here), len(to)) and here[k] == to[k]:
                    k += 1
                if k == len(here) or k == len(to):
                    continue  # an ancestor or a descendant
                parent = here[:k]
                edges.setdefault(parent, {}).setdefault(here[k], set()).add(to[k])
        print(f"== {crate} ({src}): {len(all_rs)} files ({len(test_files)} test files, {len(bins)} outside the module tree: binaries), {fn_count} non-test functions")
        for n, where, name in sorted(long_fns, reverse=True):
            flag = "OVER" if n > args.max_fn else "    "
            print(f"  {flag} fn {name}: {n} lines ({where})")
            bad += n > args.max_fn
        for n, f in sorted(long_files, reverse=True):
            print(f"  OVER file {f}: {n} lines")
            bad += 1
        biggest = max((open(f, encoding="utf-8").read().count("\n"), f) for f in all_rs)
        print(f"  longest file: {biggest[1]} ({biggest[0]} lines)")
        lib = open(os.path.join(src, "lib.rs"), encoding="utf-8").read()
        doc = "\n".join(l for l in lib.splitlines() if l.startswith("//!"))
        unmapped = [m[0] for m in mods if len(m) == 1 and not mods[m].is_test and f"[`{m[0]}`]" not in doc]
        for m in unmapped:
            print(f"  UNMAPPED module {m}: not in {src}/lib.rs's module map")
        bad += len(unmapped)
        print(f"  modules missing from the lib.rs module map: {len(unmapped)}")
        found = 0
        for parent, g in sorted(edges.items()):
            for comp in cycles(g):
                where = "::".join((crate,) + parent)
                print(f"  CYCLE under {where}: {' <-> '.join(comp)}")
                found += 1
        bad += found
        print(f"  import cycles between sibling modules: {found}")
    print("ok" if bad == 0 else f"{bad} over the limits")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
