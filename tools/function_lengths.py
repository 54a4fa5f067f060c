#!/usr/bin/env python3
"""List the C++ functions longer than a line limit (default 120) under the given folders.

    python3 tools/function_lengths.py [--max-lines N] [paths ...]   # default path: engine

A function's length is counted from the line its declaration starts on to its closing brace
(comments and blank lines included, as a reader sees it); lambdas and local classes count
towards the function that contains them. The parser is a brace counter on the source with
comments, string and character literals removed: a '{' opens a function body when it is met at
namespace or class scope after a parameter list ')' (or a constructor's member initialisers).
Exit status 1 if a function is over the limit, so that it can guard a check.
"""

import argparse
import pathlib
import re
import sys

CONTAINER = re.compile(r"\b(namespace|class|struct|union|enum|extern)\b")


def strip(text):
    """The text with comments, literals and preprocessor lines replaced by spaces (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if c == "#" and text[text.rfind("\n", 0, i) + 1:i].strip() == "":  # a preprocessor line
            j = i
            while True:
                j = text.find("\n", j)
                if j < 0 or text[j - 1] != "\\":
                    break
                j += 1
            j = n if j < 0 else j
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == 'R' and text.startswith('R"', i):
            d = text[i + 2:text.find("(", i)]
            j = text.find(")" + d + '"', i)
            j = n if j < 0 else j + len(d) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'" and not (c == "'" and i > 0 and text[i - 1].isalnum()):  # 1'000 digit separators
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(" " * (j + 1 - i))
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(text):
    """Yields (name, first line, last line) of every function body in the text."""
    src = strip(text)
    # Scopes: 'container' (namespace, class, top level), 'function', 'block' (inside a function),
    # 'init' (a braced initialiser at container scope: a member's default or a constructor's
    # member initialiser, which does not end the declaration it belongs to).
    stack = [("container", 0, "")]
    header, header_line = "", None
    line = 1
    for c in src:
        if c == "\n":
            line += 1
        kind = stack[-1][0]
        if kind != "container":
            if c == "{":
                stack.append(("block", line, ""))
            elif c == "}":
                top = stack.pop()
                if top[0] == "init":
                    header += "{}"
                if top[0] == "function":
                    yield top[2], top[1], line
                    header, header_line = "", None
            continue
        if c == "{":
            h = header.strip()
            if CONTAINER.search(h) and "(" not in h.split("=")[0]:
                stack.append(("container", line, ""))
                header, header_line = "", None
            elif re.search(r"\)\s*(const|override|final|noexcept|mutable|\s)*(->[^{]*)?$", h) or \
                    re.search(r"\)\s*:\s*", h) and re.search(r"[\w)]$", h) is None:
                name = re.findall(r"([~\w:]+(?:operator\W+)?)\s*\(", h)
                stack.append(("function", header_line or line, name[0] if name else "?"))
            else:
                stack.append(("init", line, ""))
            continue
        if c == "}":
            stack.pop() if len(stack) > 1 else None
            if kind == "container":
                header, header_line = "", None
            continue
        if c == ";":
            header, header_line = "", None
            continue
        if not c.isspace() and header_line is None:
            header_line = line
        header += c
    return


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("paths", nargs="*", default=["engine"])
    p.add_argument("--max-lines", type=int, default=120)
    a = p.parse_args()
    long_ones = []
    for root in a.paths:
        root = pathlib.Path(root)
        files = [root] if root.is_file() else sorted(
            f for f in root.rglob("*") if f.suffix in (".cpp", ".hpp", ".h", ".cc"))
        for f in files:
            for name, first, last in functions(f.read_text(errors="replace")):
                if last - first + 1 > a.max_lines:
                    long_ones.append((last - first + 1, f"{f}:{first}", name))
    for length, where, name in sorted(long_ones, reverse=True):
        print(f"{length:5d}  {where}  {name}")
    return 1 if long_ones else 0


if __name__ == "__main__":
    sys.exit(main())
