#!/usr/bin/env python3
"""Fuzz test of the input boundary: mutated copies of the project's own case files and meshes
are given to `sortflow check`, which must either accept them (exit 0) or refuse them (exit 2)
with a message that names what is wrong: a case key (`fluid.density`), a file and line
(`case.toml:12`, `'mesh.geo', line 5`) or the mesh file. Any other exit code, a signal (abort,
segfault), a run over the time limit or an unnamed refusal is a failure.

Mutations (seeded, reproducible): a value replaced by one of the wrong type, out of range,
NaN or inf; a key removed, duplicated or misspelt; an unknown key or table added; the file
truncated or garbled; the mesh file truncated, garbled or a line removed.

Usage: test_fuzz.py SORTFLOW_EXE SOURCE_DIR N_MUTANTS [SEED]
Prints one line per failure and a summary of the outcomes by mutation kind.
"""
import collections
import os
import pathlib
import random
import re
import subprocess
import sys
import tempfile

EXE, SRC, N = sys.argv[1], pathlib.Path(sys.argv[2]), int(sys.argv[3])
SEED = int(sys.argv[4]) if len(sys.argv) > 4 else 1
TIME_LIMIT = 120  # s per mutant: `check` meshes the .geo, a few seconds on this machine

CASES = sorted((SRC / "cases/examples").glob("*.toml")) + [
    SRC / "cases/jig" / f for f in ("demo.toml", "quarter.toml", "full.toml")
] + [SRC / "cases/belt_sorter/demo.toml"]

# A value line `key = value` (not a table header, not a comment), and its value.
VALUE_LINE = re.compile(r"^(\s*)([A-Za-z0-9_\-\"\.]+)\s*=\s*(.+?)\s*(#.*)?$")
BAD_VALUES = [
    '"not a number"', "-1", "0", "-1e308", "1e308", "nan", "inf", "-inf", "[1, 2]",
    "{ a = 1 }", "true", '""', "1.5", "-0.0", "[]", '"../../no/such/file.geo"', "123456789012",
]


def absolutise(text, case_dir):
    """Paths in the case file are relative to it: make them absolute so the mutant may live
    elsewhere."""
    def repl(m):
        p = m.group(2)
        if p.startswith("/"):
            return m.group(0)
        return m.group(1) + '"' + str((case_dir / p).resolve()) + '"'
    return re.sub(r'^(\s*file\s*=\s*)"([^"]*)"', repl, text, flags=re.M)


def value_lines(lines):
    return [i for i, l in enumerate(lines) if VALUE_LINE.match(l) and not l.lstrip().startswith("#")]


def mutate_case(rng, text):
    """One mutation of a case file's text: (kind, new text)."""
    lines = text.splitlines()
    vals = value_lines(lines)
    kind = rng.choice(["value", "value", "value", "remove", "duplicate", "misspell", "unknown_key",
                       "unknown_table", "truncate", "garble"])
    if kind == "value":
        i = rng.choice(vals)
        m = VALUE_LINE.match(lines[i])
        lines[i] = f"{m.group(1)}{m.group(2)} = {rng.choice(BAD_VALUES)}"
    elif kind == "remove":
        del lines[rng.choice(vals)]
    elif kind == "duplicate":
        i = rng.choice(vals)
        lines.insert(i + 1, lines[i])
    elif kind == "misspell":
        i = rng.choice(vals)
        m = VALUE_LINE.match(lines[i])
        key = m.group(2)
        j = rng.randrange(len(key))
        bad = key[:j] + rng.choice("xqz") + key[j + 1:]
        lines[i] = lines[i].replace(key, bad, 1)
    elif kind == "unknown_key":
        i = rng.choice(vals)
        lines.insert(i + 1, "bogus_setting = 1")
    elif kind == "unknown_table":
        lines.append("[bogus_table]")
        lines.append("x = 1")
    elif kind == "truncate":
        cut = rng.randrange(1, max(2, len(text)))
        return kind, text[:cut]
    elif kind == "garble":
        b = bytearray(text.encode())
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] = rng.randrange(32, 127)
        return kind, b.decode(errors="replace")
    return kind, "\n".join(lines) + "\n"


def mutate_mesh(rng, geo_text):
    kind = rng.choice(["mesh_truncate", "mesh_garble", "mesh_remove_line"])
    if kind == "mesh_truncate":
        return kind, geo_text[: rng.randrange(1, len(geo_text))]
    if kind == "mesh_garble":
        b = bytearray(geo_text.encode())
        for _ in range(rng.randint(1, 3)):
            b[rng.randrange(len(b))] = rng.choice(b"(){};,=-+*/0123456789.xyz")
        return kind, b.decode(errors="replace")
    lines = geo_text.splitlines()
    del lines[rng.randrange(len(lines))]
    return kind, "\n".join(lines) + "\n"


def names_something(stderr, keys):
    """Does the refusal say WHAT is wrong: a key, a file:line, a file?"""
    msg = stderr
    if re.search(r"[\w./-]+\.(toml|geo|msh|csv)(:\d+|', line \d+|\b)", msg):
        return True
    return any(k in msg for k in keys)


def dotted_keys(text):
    """The dotted keys of a case file ("fluid.density", "boundary.walls.kind", ...), crudely:
    enough to recognise a named key in a message."""
    keys, table = set(), ""
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("["):
            table = s.strip("[]").strip()
            keys.add(table)
            continue
        m = VALUE_LINE.match(line)
        if m and not s.startswith("#"):
            keys.add((table + "." if table else "") + m.group(2).strip('"'))
    return {k for k in keys if k}


def main():
    rng = random.Random(SEED)
    outcomes = collections.Counter()
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(N):
            src = rng.choice(CASES)
            text = absolutise(src.read_text(), src.parent)
            d = pathlib.Path(tmp) / f"m{k}"
            d.mkdir()
            mesh_line = re.search(r'^\s*file\s*=\s*"([^"]*\.geo)"', text, flags=re.M)
            if mesh_line and rng.random() < 0.2:
                kind, geo = mutate_mesh(rng, pathlib.Path(mesh_line.group(1)).read_text())
                (d / "mesh.geo").write_text(geo)
                text = text.replace(mesh_line.group(1), str(d / "mesh.geo"))
            else:
                kind, text = mutate_case(rng, text)
            case = d / "case.toml"
            case.write_text(text)
            keys = dotted_keys(text) | {"case.toml", "mesh.geo"}
            try:
                p = subprocess.run([EXE, "check", str(case)], capture_output=True, text=True,
                                   timeout=TIME_LIMIT, cwd=d, errors="replace")
                rc, err = p.returncode, p.stderr
            except subprocess.TimeoutExpired:
                rc, err = "hang", ""
            if rc == 0:
                outcome = "accepted"
            elif rc == 2 and names_something(err, keys):
                outcome = "refused"
            elif rc == 2:
                outcome = "refused_unnamed"
            elif rc == "hang":
                outcome = "hang"
            else:
                outcome = f"crash(rc={rc})"
            outcomes[(kind, outcome)] += 1
            if outcome not in ("accepted", "refused"):
                keep = pathlib.Path(os.environ.get("FUZZ_KEEP", tmp)) / f"failed_{k}.toml"
                failures.append(f"mutant {k} ({src.name}, {kind}): {outcome}: {err.strip()[:300]}")
                if "FUZZ_KEEP" in os.environ:
                    keep.write_text(text)
    by_outcome = collections.Counter()
    for (kind, outcome), n in sorted(outcomes.items()):
        print(f"{kind:18s} {outcome:18s} {n:5d}")
        by_outcome[outcome] += n
    print("summary: " + ", ".join(f"{o} {n}" for o, n in sorted(by_outcome.items())) + f" (of {N}, seed {SEED})")
    for f in failures:
        print("FAIL " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
