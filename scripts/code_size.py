#!/usr/bin/env python3
"""Prints the size of the code by layer: files and lines (.h + .cc) per folder, in the order of
ARCHITECTURE.md, then the largest files and the largest functions.

A function is counted from its first line to the closing brace at column 0, which is how
clang-format lays out the functions of this code base (a function body inside a class is not
counted on its own). Run from the checkout: python3 scripts/code_size.py [--top N]
"""
import argparse
import os
import re

FOLDERS = ("core capture synth reconstruct landmarks interpolate select export animate report "
           "pipeline app").split()
NOT_A_FUNCTION = ("namespace", "using", "struct", "class", "enum", "template", "#",
                  "static_assert", "typedef")
HEAD = re.compile(r"^[A-Za-z].*?\b([A-Za-z_][A-Za-z_0-9:~]*)\(")


def functions(lines):
    """(length, name) of every top-level function in a file's lines."""
    out, start, name = [], None, None
    for i, line in enumerate(lines):
        if start is None:
            m = HEAD.match(line)
            if not m or line.startswith(NOT_A_FUNCTION) or line.rstrip().endswith(";"):
                continue
            j = i
            while j < len(lines) and "{" not in lines[j] and not lines[j].rstrip().endswith(";"):
                j += 1
            if j < len(lines) and "{" in lines[j]:
                start, name = i, m.group(1)
        elif line.startswith("}"):
            out.append((i - start + 1, name))
            start = None
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--top", type=int, default=5, help="how many files and functions")
    args = parser.parse_args()
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    files, funcs = [], []
    print("folder        files  lines")
    for folder in FOLDERS:
        path = os.path.join(root, folder)
        names = sorted(f for f in os.listdir(path) if f.endswith((".h", ".cc")))
        total = 0
        for f in names:
            with open(os.path.join(path, f), errors="replace") as text:
                lines = text.read().split("\n")
            total += len(lines) - 1
            files.append((len(lines) - 1, folder + "/" + f))
            funcs += [(n, folder + "/" + f, name) for n, name in functions(lines)]
        print(f"{folder:12s} {len(names):6d} {total:6d}")
    print("\nlargest files:")
    for n, f in sorted(files, reverse=True)[:args.top]:
        print(f"  {n:5d}  {f}")
    print("largest functions:")
    for n, f, name in sorted(funcs, reverse=True)[:args.top]:
        print(f"  {n:5d}  {name} ({f})")


if __name__ == "__main__":
    main()
