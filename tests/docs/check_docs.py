"""Checks the Markdown files of the source tree: every relative link resolves to a file or folder, and
every page is listed in its index (docs/README.md lists every page under docs/, docs/benchmarks.md every
part in docs/benchmarks/, docs/commands/README.md every command page). Prints what is wrong; exit 1 if any.

    python3 tests/docs/check_docs.py SOURCE_DIR
"""
import os
import pathlib
import re
import sys

root = pathlib.Path(sys.argv[1]).resolve()
problems = []


def markdown_files():
    for folder, dirs, files in os.walk(root):
        # Skip git's folder, build trees (they hold a CMakeCache.txt) and the demo's output.
        dirs[:] = [d for d in dirs if not d.startswith(".") and d != "out"
                   and not (pathlib.Path(folder, d) / "CMakeCache.txt").exists()]
        for name in files:
            if name.endswith(".md"):
                yield pathlib.Path(folder, name)


def links(path):
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)  # links inside code blocks are examples
    text = re.sub(r"`[^`\n]*`", "", text)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue  # a URL or an anchor in the same page
        yield target.split("#", 1)[0]


linked = {}
for md in markdown_files():
    targets = set()
    for target in links(md):
        resolved = (md.parent / target).resolve()
        if not resolved.exists():
            problems.append(f"{md.relative_to(root)}: link to {target}, which does not exist")
        targets.add(resolved)
    linked[md.resolve()] = targets


def check_index(index, pages):
    index = (root / index).resolve()
    for page in sorted(pages):
        if page.resolve() != index and page.resolve() not in linked.get(index, set()):
            problems.append(f"{index.relative_to(root)} does not list {page.relative_to(root)}")


docs = root / "docs"
check_index("docs/README.md", [p for p in docs.rglob("*.md") if p.name != "README.md" or p.parent != docs])
check_index("docs/benchmarks.md", [p for p in (docs / "benchmarks").glob("*.md") if p.name != "README.md"])
check_index("docs/commands/README.md", (docs / "commands").glob("*.md"))

for problem in problems:
    print(problem)
if problems:
    sys.exit(f"{len(problems)} problem(s) in the Markdown files")
print("Markdown links resolve and every page is in its index")
