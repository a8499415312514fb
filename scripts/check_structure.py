#!/usr/bin/env python3
"""Checks that facecap's folders are its layers (ARCHITECTURE.md).

  scripts/check_structure.py [--root DIR]

Fails (exit 1, one line per finding) when
  - a source file of a layer folder includes a header of a higher layer, of a sibling, or of
    synth/ (which only app/, the tests and the benchmarks may use);
  - a layer folder's CMakeLists.txt builds anything but its one library (app/: its one
    executable), links a library of a folder it may not include, or leaves out one of the
    folder's .cc files;
  - a file of a layer folder sits outside its CMakeLists.txt's sources, or a folder of the
    checkout holds C++ sources but is not a layer, tests/, benchmarks/;
  - a test folder (tests/NAME/) is not named after a layer (or support/, fuzz/).
Prints a one-line summary and exits 0 otherwise.
"""
import argparse
import os
import re
import sys

# Lowest first. A folder may include headers of its own folder and of the folders of lower rank,
# except synth/ (only app/); folders of the same rank are siblings and may not include each other.
LAYERS = [
    ("core", 0),
    ("capture", 1),
    ("synth", 2),
    ("reconstruct", 2),
    ("landmarks", 3),
    ("interpolate", 4),
    ("select", 5),
    ("export", 6),
    ("animate", 7),
    ("report", 8),
    ("pipeline", 9),
    ("app", 10),
]
RANK = dict(LAYERS)
ONLY_FOR_APP = {"synth"}
TEST_FOLDERS = set(RANK) | {"support", "fuzz"}
FREE_FOLDERS = {"tests", "benchmarks", "build", "node_modules", "docs", "scripts", "configs",
                "demo"}

INCLUDE = re.compile(r'^\s*#\s*include\s+"([a-z_0-9]+)/([^"]+)"')
TARGET = re.compile(r"\b(add_library|add_executable)\s*\(\s*([A-Za-z0-9_]+)")
LIBRARY = re.compile(r"\bfacecap_([a-z_]+)\b")


def may_include(folder, target):
    if target == folder:
        return True
    if folder == "app":
        return target in RANK
    if target in ONLY_FOR_APP:
        return False
    return target in RANK and RANK[target] < RANK[folder]


def why_not(folder, target):
    if target in ONLY_FOR_APP:
        return f"{target}/ is the synthetic rig: only app/, tests and benchmarks use it"
    if target not in RANK:
        return f"{target}/ is not a layer"
    if RANK[target] == RANK[folder]:
        return f"{target}/ is a sibling of {folder}/ (same layer)"
    return f"{target}/ is a higher layer than {folder}/"


def strip_cmake_comments(text):
    return "\n".join(line.split("#", 1)[0] for line in text.splitlines())


def check(root):
    findings = []
    files = 0
    for folder, _ in LAYERS:
        path = os.path.join(root, folder)
        if not os.path.isdir(path):
            findings.append(f"{folder}/: the layer's folder is missing")
            continue
        sources = sorted(f for f in os.listdir(path) if f.endswith((".h", ".cc")))
        for name in sources:
            files += 1
            rel = f"{folder}/{name}"
            with open(os.path.join(path, name), encoding="utf-8") as f:
                for number, line in enumerate(f, 1):
                    m = INCLUDE.match(line)
                    if not m:
                        continue
                    target = m.group(1)
                    if not os.path.isdir(os.path.join(root, target)):
                        continue  # a system or library header with a folder ("nlohmann/json.hpp")
                    if not may_include(folder, target):
                        findings.append(f"{rel}:{number}: includes {target}/{m.group(2)}: "
                                        f"{why_not(folder, target)}")
        cmake = os.path.join(path, "CMakeLists.txt")
        if not os.path.isfile(cmake):
            findings.append(f"{folder}/: no CMakeLists.txt")
            continue
        with open(cmake, encoding="utf-8") as f:
            text = strip_cmake_comments(f.read())
        targets = TARGET.findall(text)
        wanted = ("add_executable", "facecap") if folder == "app" else (
            "add_library", f"facecap_{folder}")
        if targets != [wanted]:
            built = ", ".join(f"{kind} {name}" for kind, name in targets) or "nothing"
            findings.append(f"{folder}/CMakeLists.txt: builds {built}; it must build "
                            f"{wanted[1]} and nothing else")
        for library in sorted(set(LIBRARY.findall(text))):
            if library in ("warnings",) or library == folder:
                continue
            if not may_include(folder, library):
                findings.append(f"{folder}/CMakeLists.txt: links facecap_{library}: "
                                f"{why_not(folder, library)}")
        listed = set(re.findall(r"\b([a-z_0-9]+\.cc)\b", text))
        for name in sources:
            if name.endswith(".cc") and name not in listed:
                findings.append(f"{folder}/{name}: not a source of {folder}/CMakeLists.txt")
    for entry in sorted(os.listdir(root)):
        path = os.path.join(root, entry)
        if entry.startswith(".") or not os.path.isdir(path) or entry in RANK:
            continue
        if entry in FREE_FOLDERS or entry.startswith("build"):
            continue
        if any(f.endswith((".h", ".cc")) for f in os.listdir(path)):
            findings.append(f"{entry}/: holds C++ sources but is not a layer (ARCHITECTURE.md)")
    tests = os.path.join(root, "tests")
    for entry in sorted(os.listdir(tests)):
        if os.path.isdir(os.path.join(tests, entry)) and entry not in TEST_FOLDERS:
            findings.append(f"tests/{entry}/: not named after a layer")
    return findings, files


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=os.path.join(os.path.dirname(__file__), ".."))
    args = parser.parse_args()
    root = os.path.abspath(args.root)
    findings, files = check(root)
    for line in findings:
        print(line)
    if findings:
        print(f"check_structure: {len(findings)} finding(s); the layers are in ARCHITECTURE.md",
              file=sys.stderr)
        return 1
    print(f"check_structure: {len(LAYERS)} layers, {files} files, every include and link "
          "points down")
    return 0


if __name__ == "__main__":
    sys.exit(main())
