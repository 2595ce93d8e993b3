#!/usr/bin/env python3
"""The house rules of the Rust sources, checked: no file over 800 lines, no
function over 120 lines and no import circle between files.

usage: scripts/check_house.py [--max-lines N] [--max-fn-lines N] [CRATE_SRC ...]
(default: src python/src web/src). Exit 1 with a list of what breaks a rule.

A function's length is counted from its `fn` line to its closing brace
(strings and comments left out), test functions included.

An import is a path that names an item of another file of the same crate
(`crate::a::b::Item`, `super::Item`, `self::x::Item`, in a `use` or in code).
A re-export (`pub use x::Y` in a module's file) is followed to the file that
defines the item, so a facade does not count as the item's home; `mod x;`
declarations are not imports. Test modules (`#[cfg(test)] mod tests { ... }`
at the end of a file) are left out: a file's tests may use anything above it.
A circle is a strongly connected set of two or more files.
"""
import os
import re
import sys

IDENT = r"[A-Za-z_][A-Za-z0-9_]*"


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    out = []
    for line in text.splitlines():
        line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
        out.append(line.split("//")[0])
    return "\n".join(out)


def drop_tests(text):
    """Everything from a `#[cfg(test)]` item on is test code."""
    m = re.search(r"#\[cfg\(test\)\]\s*(pub\s+)?mod\s+\w+\s*\{", text)
    return text[: m.start()] if m else text


def expand_use(tree):
    """`a::{b, c::{d, e}}` -> ["a::b", "a::c::d", "a::c::e"]."""
    tree = re.sub(r"\s+", "", tree)
    i = tree.find("{")
    if i < 0:
        return [tree]
    prefix = tree[:i]
    depth, parts, start = 0, [], i + 1
    for j in range(i, len(tree)):
        ch = tree[j]
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0:
                parts.append(tree[start:j])
                break
        elif ch == "," and depth == 1:
            parts.append(tree[start:j])
            start = j + 1
    out = []
    for p in parts:
        if p:
            out += [prefix + q for q in expand_use(p)]
    return out


class Crate:
    def __init__(self, root):
        self.root = root
        self.files = {}  # module path tuple -> file
        for base, _, names in os.walk(root):
            for name in names:
                if not name.endswith(".rs"):
                    continue
                path = os.path.join(base, name)
                rel = os.path.relpath(path, root)[:-3].split(os.sep)
                if rel[-1] in ("mod", "lib", "main"):
                    rel = rel[:-1]
                if rel and rel[0] == "bin":
                    continue
                self.files.setdefault(tuple(rel), path)
        self.text = {}
        for mod, path in self.files.items():
            with open(path, encoding="utf-8") as f:
                self.text[mod] = drop_tests(strip_comments(f.read()))
        self.reexports = {mod: self._reexports(mod) for mod in self.files}

    def _uses(self, mod, only_pub=None):
        text = self.text[mod]
        for m in re.finditer(r"(^|\n)\s*(pub(\([^)]*\))?\s+)?use\s+([^;]+);", text):
            is_pub = bool(m.group(2))
            if only_pub is not None and is_pub != only_pub:
                continue
            for p in expand_use(m.group(4)):
                p = re.sub(r"as" + IDENT + "$", "", p) if "::" in p else p
                p = re.sub(r"\bas\b.*$", "", p)
                yield p

    def _absolute(self, mod, path):
        parts = [x for x in path.split("::") if x]
        if not parts:
            return None
        if parts[0] == "crate":
            return list(parts[1:])
        if parts[0] in ("self", "super"):
            base = list(mod)
            while parts and parts[0] in ("self", "super"):
                if parts.pop(0) == "super":
                    if not base:
                        return None
                    base.pop()
            return base + parts
        # a path relative to this module: a child module's item
        if tuple(list(mod) + [parts[0]]) in self.files:
            return list(mod) + parts
        return None

    def _reexports(self, mod):
        out = {}
        for p in self._uses(mod, only_pub=True):
            m = re.match(r"^(.*?)(\s*as\s*(" + IDENT + "))?$", p)
            full = self._absolute(mod, m.group(1))
            if full is None:
                continue
            name = full[-1] if full[-1] != "*" else "*"
            out.setdefault(name, []).append(full)
        return out

    def resolve(self, parts, seen=None):
        """The file that defines the item named by `parts`, following re-exports."""
        seen = seen or set()
        for k in range(len(parts), -1, -1):
            mod = tuple(parts[:k])
            if mod in self.files:
                rest = parts[k:]
                if rest and (mod, rest[0]) not in seen:
                    seen.add((mod, rest[0]))
                    ex = self.reexports[mod]
                    for target in ex.get(rest[0], []):
                        return self.resolve(target + rest[1:], seen)
                    for target in ex.get("*", []):
                        base = target[:-1]
                        r = self.resolve(base + rest, seen)
                        if r != tuple(base) and r is not None:
                            return r
                return mod
        return None

    def edges(self):
        out = {mod: set() for mod in self.files}
        for mod in self.files:
            text = self.text[mod]
            paths = list(self._uses(mod, only_pub=False))
            code = re.sub(r"(^|\n)\s*(pub(\([^)]*\))?\s+)?use\s+[^;]+;", "\n", text)
            paths += re.findall(r"\b((?:crate|super|self)(?:::" + IDENT + r")+)", code)
            # a child module named in code (`convert::channel_tracks(...)`)
            for m in re.finditer(r"(?<![:\w])(" + IDENT + r")((?:::" + IDENT + r")+)", code):
                if tuple(list(mod) + [m.group(1)]) in self.files:
                    paths.append(m.group(1) + m.group(2))
            for p in paths:
                full = self._absolute(mod, p)
                if full is None:
                    continue
                if full and full[-1] == "*":
                    full = full[:-1]
                target = self.resolve(full)
                if target is not None and target != mod:
                    out[mod].add(target)
        return out


def circles(edges):
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]
    sys.setrecursionlimit(10000)

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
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

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


FN = re.compile(
    r'^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?(extern\s+"[^"]*"\s+)?fn\s+(\w+)'
)


def long_functions(path, limit):
    """(lines, line number, name) of each function of `path` over `limit`."""
    with open(path, encoding="utf-8") as f:
        lines = f.read().splitlines()
    plain = [
        re.sub(r"'(\\.|[^'\\])'", "''", re.sub(r'"(\\.|[^"\\])*"', '""', line)).split("//")[0]
        for line in lines
    ]
    out = []
    for i, line in enumerate(lines):
        m = FN.match(line)
        if not m:
            continue
        depth, started, j = 0, False, i
        while j < len(lines):
            s = plain[j]
            if not started and ";" in s and "{" not in s:
                break
            depth += s.count("{") - s.count("}")
            started = started or "{" in s
            if started and depth <= 0:
                break
            j += 1
        if started and j - i + 1 > limit:
            out.append((j - i + 1, i + 1, m.group(7)))
    return out


def main():
    args = sys.argv[1:]
    limit, fn_limit = 800, 120
    while args[:1] in (["--max-lines"], ["--max-fn-lines"]):
        if args[0] == "--max-lines":
            limit = int(args[1])
        else:
            fn_limit = int(args[1])
        args = args[2:]
    roots = args or ["src", "python/src", "web/src"]
    problems = []
    for root in roots:
        if not os.path.isdir(root):
            continue
        crate = Crate(root)
        for mod, path in sorted(crate.files.items()):
            with open(path, encoding="utf-8") as f:
                n = sum(1 for _ in f)
            if n > limit:
                problems.append(f"{path}: {n} lines (at most {limit})")
            for n, line, name in long_functions(path, fn_limit):
                problems.append(f"{path}:{line}: fn {name} is {n} lines (at most {fn_limit})")
        for comp in circles(crate.edges()):
            names = ", ".join(crate.files[m] for m in comp)
            problems.append(f"import circle in {root}: {names}")
    for p in problems:
        print(p)
    if problems:
        sys.exit(1)
    print(f"house: no file over {limit} lines, no function over {fn_limit}, no import circle in", ", ".join(roots))


if __name__ == "__main__":
    main()
