#!/usr/bin/env python3
"""check_layout.py — the repo's structural rules, checked (docs/design.md#modules):

  includes   a module includes only the brdfkit headers of the modules below it;
  libraries  each outside library's headers appear only in its home (one module, often one file);
  sizes      no library source file over 800 lines, no function outside tests over 120 lines;
  citations  no comment cites a document outside the repo or an issue number.

Usage: scripts/check_layout.py [--root DIR] [CHECK ...]   (default: every check)
Prints one line per violation and exits 1 if there is any, 0 otherwise.
"""
import argparse
import os
import re
import sys

# Who may include whom (docs/design.md#modules). A module always sees itself.
ALLOWED = {
    "core": set(),
    "data_formats": {"core"},
    "acquisition": {"core", "data_formats"},
    "fitting": {"core", "data_formats"},
    "daylight": {"core", "data_formats"},
    "render": {"core", "data_formats", "daylight"},
    "report": {"core", "data_formats"},
    "cli": {"core", "data_formats", "acquisition", "fitting", "daylight", "render", "report"},
}
LIBRARY_MODULES = ["core", "data_formats", "acquisition", "fitting", "daylight", "render", "report"]
CODE_DIRS = LIBRARY_MODULES + ["cli", "bench", "fuzz"]

# An outside library's headers (regex on the include path) and the files or folders allowed to
# include them (prefix match on the repo-relative path).
LIBRARY_HOMES = [
    (r"^OpenEXR/|^Imath/", ["data_formats/src/exr_io.cpp", "tests/data_formats/", "fuzz/"]),
    (r"^embree3/", ["render/src/embree_scene.cpp", "bench/", "tests/render/"]),
    (r"^libusb", ["acquisition/src/transport_libusb.cpp", "tests/acquisition/umockdev/"]),
    (r"^ceres/", ["fitting/src/", "tests/fitting/"]),
    (r"^opencv2/", ["data_formats/src/ldr_image.cpp", "daylight/src/", "bench/", "tests/report/",
                    "tests/daylight/", "tests/cli/"]),
    (r"^tiny_obj_loader", ["render/src/mesh.cpp"]),
    (r"^mpi\.h$", ["cli/render_mpi.cpp"]),
]

MAX_FILE_LINES = 800
MAX_FUNCTION_LINES = 120

INCLUDE_RE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', re.M)


def files_under(root, dirs, exts):
    for d in dirs:
        top = os.path.join(root, d)
        for dirpath, _, names in os.walk(top):
            for n in sorted(names):
                if n.endswith(exts):
                    yield os.path.relpath(os.path.join(dirpath, n), root)


def check_includes(root):
    bad = []
    for rel in files_under(root, CODE_DIRS + ["tests"], (".h", ".cpp", ".inc")):
        top = rel.split(os.sep)[0]
        if top == "tests":
            top = rel.split(os.sep)[1] if rel.count(os.sep) > 1 else ""
        if top not in ALLOWED:
            continue
        text = open(os.path.join(root, rel), encoding="utf-8").read()
        for inc in INCLUDE_RE.findall(text):
            m = re.match(r"brdfkit/([a-z_]+)/", inc)
            if m and m.group(1) != top and m.group(1) not in ALLOWED[top]:
                bad.append(f"{rel}: includes <{inc}>, but {top} may use only "
                           f"{', '.join(sorted(ALLOWED[top])) or 'nothing else'}")
    return bad


def check_library_homes(root):
    bad = []
    for rel in files_under(root, CODE_DIRS + ["tests"], (".h", ".cpp")):
        text = open(os.path.join(root, rel), encoding="utf-8").read()
        for inc in INCLUDE_RE.findall(text):
            for pattern, homes in LIBRARY_HOMES:
                if re.search(pattern, inc) and not any(rel.startswith(h) for h in homes):
                    bad.append(f"{rel}: includes <{inc}>, whose home is {' or '.join(homes)}")
    return bad


def strip_code(src):
    """Comments and string literals blanked out, newlines kept (for brace matching)."""
    out, i, n = [], 0, len(src)
    while i < n:
        if src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
            continue
        if src.startswith("/*", i):
            j = src.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * src.count("\n", i, j))
            i = j
            continue
        raw = re.match(r'R"([^(\s]*)\(', src[i:i + 20])
        if raw:
            end = ")" + raw.group(1) + '"'
            j = src.find(end, i + raw.end())
            j = n if j < 0 else j + len(end)
            out.append('""' + "\n" * src.count("\n", i, j))
            i = j
            continue
        c = src[i]
        if c == '"' or (c == "'" and not (i > 0 and (src[i - 1].isalnum()))):
            j = i + 1
            while j < n and src[j] != c:
                j += 2 if src[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
            continue
        out.append(c)
        i += 1
    return "".join(out)


def function_lengths(text):
    """(lines, first line, signature tail) of every function body at namespace or class scope."""
    code = strip_code(text)
    found, stack, line = [], [], 1
    for i, c in enumerate(code):
        if c == "\n":
            line += 1
        elif c == "{":
            k = i - 1
            while k >= 0 and code[k] not in ";{}":
                k -= 1
            head = " ".join(code[k + 1:i].split())
            kind = "block"
            if not any(s[0] == "function" for s in stack):
                scope = re.search(r"\b(namespace|class|struct|union|enum)\b[^()]*$", head)
                if not scope and not head.endswith("=") and not head.startswith("extern") and ")" in head:
                    kind = "function"
            stack.append((kind, line, head[-70:]))
        elif c == "}" and stack:
            kind, first, head = stack.pop()
            if kind == "function":
                found.append((line - first + 1, first, head))
    return found


def check_sizes(root):
    bad = []
    for rel in files_under(root, LIBRARY_MODULES, (".cpp", ".h")):
        lines = open(os.path.join(root, rel), encoding="utf-8").read().count("\n")
        if lines > MAX_FILE_LINES:
            bad.append(f"{rel}: {lines} lines, more than {MAX_FILE_LINES} for a library file")
    for rel in files_under(root, CODE_DIRS, (".cpp", ".h")):
        if "cie_tables" in rel:
            continue
        for length, first, head in function_lengths(open(os.path.join(root, rel), encoding="utf-8").read()):
            if length > MAX_FUNCTION_LINES:
                bad.append(f"{rel}:{first}: a function of {length} lines (over {MAX_FUNCTION_LINES}): {head}")
    return bad


# Our own tracker's issues are written "issue 8"; another project's public issues ("Aravis
# issue #301") can be opened by anyone and stay.
CITATION_RE = re.compile(r"\b(DESIGN|ACQUISITION)(\.md| §| \d)|\b[Ii]ssues? \d+")


def check_citations(root):
    bad = []
    exts = (".h", ".cpp", ".inc", ".txt", ".cmake", ".sh", ".py")
    paths = list(files_under(root, CODE_DIRS + ["tests", "scripts", "cmake"], exts))
    paths += [p for p in ["CMakeLists.txt", ".ci/run", "fuzz/run", "bench/run"] if os.path.exists(os.path.join(root, p))]
    for rel in paths:
        if rel == os.path.join("scripts", "check_layout.py"):
            continue
        for number, text in enumerate(open(os.path.join(root, rel), encoding="utf-8"), 1):
            if CITATION_RE.search(text):
                bad.append(f"{rel}:{number}: cites what the repo cannot open: {text.strip()[:90]}")
    return bad


CHECKS = {"includes": check_includes, "libraries": check_library_homes, "sizes": check_sizes,
          "citations": check_citations}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    parser.add_argument("checks", nargs="*", choices=[[]] + list(CHECKS), default=[])
    args = parser.parse_args()
    failed = 0
    for name in args.checks or list(CHECKS):
        problems = CHECKS[name](os.path.abspath(args.root))
        for p in problems:
            print(f"{name}: {p}")
        failed += len(problems)
        if not problems:
            print(f"{name}: ok")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
