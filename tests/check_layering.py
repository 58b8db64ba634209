"""The layering test: every #include "..." of our own code names a header of the
including target or of a target it links: directly, or through the public links of
one it links. A header belongs to the target that compiles the .cpp of the same name
beside it, else to the targets with sources in its folder (any of them will do). The
target graph has no cycles.

Usage: check_layering.py BUILD/layering.json SOURCE_ROOT   (layering.json: CMakeLists.txt)
"""
import json
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
GENEX_TARGET = re.compile(r"[A-Za-z0-9_:\-]+")


def link_names(entries, targets, aliases, public_only):
    """Our targets among a LINK_LIBRARIES or INTERFACE_LINK_LIBRARIES list."""
    names = set()
    for entry in entries:
        if public_only and entry.startswith("$<LINK_ONLY:"):
            continue  # a private link of a static library
        for word in GENEX_TARGET.findall(entry):  # both branches of a $<IF:...>
            word = aliases.get(word, word)
            if word in targets:
                names.add(word)
    return names


def main():
    layering_file, root = sys.argv[1], os.path.realpath(sys.argv[2])
    with open(layering_file) as f:
        targets = json.load(f)
    aliases = {"lidarloc::" + name[len("lidarloc_"):]: name for name in targets if name.startswith("lidarloc_")}

    # An INTERFACE library has its links in public_links only.
    links = {t: link_names(v["links"] + v["public_links"], targets, aliases, False) for t, v in targets.items()}
    public = {t: link_names(v["public_links"], targets, aliases, True) for t, v in targets.items()}

    def public_closure(t, seen):
        for d in public[t]:
            if d not in seen:
                seen.add(d)
                public_closure(d, seen)
        return seen

    allowed = {}
    for t in targets:
        a = {t}
        for d in links[t]:
            a.add(d)
            public_closure(d, a)
        allowed[t] = a

    sources = {}  # absolute path of every compiled file -> its target
    folders = {}  # folder -> targets with sources there
    for t, v in targets.items():
        for s in v["sources"]:
            if not s:
                continue
            path = os.path.realpath(s if os.path.isabs(s) else os.path.join(v["dir"], s))
            sources.setdefault(path, set()).add(t)
            folders.setdefault(os.path.dirname(path), set()).add(t)

    def owners(header):
        stem = os.path.splitext(header)[0]
        for ext in (".cpp", ".h"):
            if stem + ext in sources:
                return sources[stem + ext]
        return folders.get(os.path.dirname(header), set())

    # Every file of our code: the compiled ones, and the headers with their owners.
    files = {path: ts for path, ts in sources.items() if path.startswith(root + os.sep)}
    for folder in ("app", "viz", "pipeline", "plots"):
        for dirpath, _, names in os.walk(os.path.join(root, folder)):
            for name in names:
                path = os.path.join(dirpath, name)
                if name.endswith(".h") and path not in files:
                    files[path] = owners(path)

    problems = []
    checked = 0
    for file, ts in sorted(files.items()):
        if not ts:
            problems.append(f"{os.path.relpath(file, root)} belongs to no target")
            continue
        # A compiled file must be allowed in every target that compiles it; a header of
        # a folder of several targets in one of them.
        must_allow = ts if file in sources or len(ts) == 1 else None
        with open(file, errors="replace") as f:
            text = f.read()
        for included in INCLUDE.findall(text):
            target_path = os.path.realpath(os.path.join(root, included))
            if not os.path.exists(target_path):
                continue  # a generated or system header
            checked += 1
            owned_by = owners(target_path)
            where = os.path.relpath(file, root)
            if not owned_by:
                problems.append(f"{where} includes {included}, which no target owns")
            elif must_allow is None and not any(owned_by & allowed[t] for t in ts):
                problems.append(f"{where} ({' or '.join(sorted(ts))}) includes {included} of "
                                f"{' or '.join(sorted(owned_by))}, which none of them links")
            for t in sorted(must_allow or []):
                if not owned_by & allowed[t]:
                    problems.append(f"{where} ({t}) includes {included} of {' or '.join(sorted(owned_by))}, "
                                    f"which {t} does not link")

    # No cycles among the targets.
    state = {}

    def visit(t, stack):
        state[t] = "open"
        for d in sorted(links[t]):
            if state.get(d) == "open":
                problems.append("cycle: " + " -> ".join(stack[stack.index(d):] + [d]))
            elif d not in state:
                visit(d, stack + [d])
        state[t] = "done"

    for t in sorted(targets):
        if t not in state:
            visit(t, [t])

    for p in sorted(set(problems)):
        print(p)
    print(f"{checked} includes of {len(files)} files in {len(targets)} targets checked; {len(set(problems))} problems")
    return 1 if problems or checked == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
