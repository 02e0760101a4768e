#!/usr/bin/env python3
# Fails when a library's sources #include a module it does not link (directly, or through the
# PUBLIC links of what it links), so the "Depends on" lines and the CMake graph cannot drift.
# Depends on: Python 3 alone; reads renderer/, server/ and protocol/ CMakeLists.txt files
# (ctest runs it as check_includes).
"""Usage: check_includes.py [SOURCE_ROOT]

A module is a folder (renderer/core, server/store, protocol); its target is the add_library()
whose sources lie in it. Every "renderer/...", "server/..." or "protocol/..." include of a file
in a module's folder must name the module itself or one it may use: those it links PUBLIC or
PRIVATE, and transitively what those link PUBLIC (or INTERFACE).
"""
import os
import re
import sys

ROOTS = ("renderer", "server", "protocol")
KEYWORDS = {"PUBLIC", "PRIVATE", "INTERFACE", "STATIC", "SHARED", "OBJECT"}
INCLUDE = re.compile(r'^\s*#\s*include\s+"((?:renderer|server|protocol)/[^"]+)"')


def commands(text, name):
    """The argument lists of every call of CMake command `name` in `text` (comments dropped)."""
    text = re.sub(r"#[^\n]*", "", text)
    for m in re.finditer(r"\b" + name + r"\s*\(([^)]*)\)", text):
        yield m.group(1).split()


def read_targets(root):
    """(folder -> target, target -> {"PUBLIC": [...], "PRIVATE": [...]}) of the ivie libraries."""
    owner, links = {}, {}
    for top in ROOTS:
        for folder, _, files in os.walk(os.path.join(root, top)):
            if "CMakeLists.txt" not in files:
                continue
            with open(os.path.join(folder, "CMakeLists.txt")) as f:
                text = f.read()
            here = os.path.relpath(folder, root)
            for args in commands(text, "add_library"):
                target = args[0]
                links.setdefault(target, {"PUBLIC": [], "PRIVATE": []})
                for src in args[1:]:
                    if src in KEYWORDS:
                        continue
                    # A generated source (${CMAKE_CURRENT_BINARY_DIR}/apidoc/x.cpp) belongs to the
                    # folder of the same name in the source tree.
                    src = re.sub(r"^\$\{CMAKE_CURRENT_(BINARY|SOURCE)_DIR\}/", "", src)
                    owner[os.path.normpath(os.path.join(here, os.path.dirname(src)))] = target
            for args in commands(text, "target_link_libraries"):
                target, scope = args[0], "PUBLIC"  # the plain signature links PUBLIC
                for a in args[1:]:
                    if a in ("PUBLIC", "PRIVATE", "INTERFACE"):
                        scope = "PUBLIC" if a == "INTERFACE" else a
                    elif a.startswith("ivie_"):
                        links.setdefault(target, {"PUBLIC": [], "PRIVATE": []})[scope].append(a)
    return owner, links


def usable(target, links):
    """The targets whose headers `target` may include."""
    seen = {target}
    direct = links.get(target, {})
    todo = direct.get("PUBLIC", []) + direct.get("PRIVATE", [])
    while todo:
        t = todo.pop()
        if t in seen:
            continue
        seen.add(t)
        todo.extend(links.get(t, {}).get("PUBLIC", []))
    return seen


def main():
    here = os.path.join(os.path.dirname(__file__), "..")
    root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else here)
    owner, links = read_targets(root)
    violations = []
    for folder, target in sorted(owner.items()):
        allowed = usable(target, links)
        path = os.path.join(root, folder)
        for name in sorted(os.listdir(path)):
            if not name.endswith((".h", ".cpp", ".in")):
                continue
            with open(os.path.join(path, name), errors="replace") as f:
                for number, line in enumerate(f, 1):
                    m = INCLUDE.match(line)
                    if not m:
                        continue
                    included = os.path.dirname(m.group(1))
                    other = owner.get(included)
                    where = f"{folder}/{name}:{number}"
                    if other is None:
                        violations.append(f"{where}: {m.group(1)} belongs to no library")
                    elif other not in allowed:
                        violations.append(
                            f"{where}: {target} includes {m.group(1)} but does not link {other}")
    for v in violations:
        print(v)
    print(f"check_includes: {len(owner)} libraries, {len(violations)} includes of unlinked modules")
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main())
