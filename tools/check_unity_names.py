#!/usr/bin/env python3
"""Names that two source files of one CMake target both define with internal linkage.

The sanitizer suite (tools/test-sanitize) is a unity build: CMake compiles up to 8 source files of
a target as one translation unit. Two such files may then not both define a name of internal
linkage in the same namespace: what their anonymous namespaces hold, `static` functions and
variables at namespace scope, and namespace-scope `const` / `constexpr` variables (internal in
C++17 unless `inline` or `extern`), nor `#define` the same macro. File by file (the Release
build) that is legal, so such a clash used to show up only in the sanitizer build, late in CI
(bd2083c). This check runs in the Release suite in a second and fails with the names and files.

It reads C++ well enough for this code base, not in general: comments, literals and preprocessor
lines are removed, and declarations are recognised at namespace scope by their shape. A function
clashes only with an identical signature (overloads are legal); an alias only with a different
type (repeating `using X = T;` is legal).

Usage: check_unity_names.py SOURCES_LIST   (lines "target<TAB>file;file;...", written by CMake)
       check_unity_names.py --self-test
"""
import collections
import re
import sys
import tempfile
from pathlib import Path

SOURCE_SUFFIXES = (".cpp", ".cc", ".cxx")


def strip_code(text):
    """The text without comments and literal contents; #define names returned separately."""
    macros = re.findall(r"^[ \t]*#[ \t]*define[ \t]+(\w+)", text, flags=re.M)
    out = []
    i, n = 0, len(text)
    at_line_start = True
    while i < n:
        c = text[i]
        if at_line_start and c == "#":  # a preprocessor line, with its continuations
            while i < n and text[i] != "\n":
                i += 2 if text.startswith("\\\n", i) else 1
            continue
        if c in " \t":
            out.append(c)
            i += 1
            continue
        if c == "\n":
            out.append(c)
            at_line_start = True
            i += 1
            continue
        at_line_start = False
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            i = n if j < 0 else j + 2
            out.append(" ")
        elif c == "R" and text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) if m else -1
            i = n if end < 0 else end + len(m.group(1)) + 2
            out.append('""')
        elif c in "\"'":
            if c == "'" and i > 0 and text[i - 1].isalnum():  # digit separator 1'000
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            i = j + 1
            out.append(c + c)
        else:
            out.append(c)
            i += 1
    return "".join(out), macros


def skip_template_prefix(head):
    head = head.lstrip()
    while head.startswith("template"):
        k = head.find("<")
        if k < 0:
            return head
        depth, j = 0, k
        while j < len(head):
            depth += head[j] == "<"
            depth -= head[j] == ">"
            j += 1
            if depth == 0:
                break
        head = head[j:].lstrip()
    return head


def split_top_level(head, ch):
    """Index of the first ch outside (), <> and [] in head, or -1."""
    depth = 0
    for k, c in enumerate(head):
        if c == ch and depth == 0:
            return k
        if c in "([":
            depth += 1
        elif c in ")]":
            depth -= 1
    return -1


def declaration_key(head, has_body, in_anonymous):
    """(kind, name, detail) for a namespace-scope declaration of internal linkage, or None."""
    head = " ".join(skip_template_prefix(head).split())
    if not head:
        return None
    m = re.match(r"(?:class|struct|union|enum(?: class| struct)?)\s+(?:\[\[[^\]]*\]\]\s*)?(\w+)", head)
    if m:
        if not has_body or not in_anonymous:
            return None  # a forward declaration, or a class of external linkage
        return ("type", m.group(1), "")
    m = re.match(r"using\s+(\w+)\s*=\s*(.+)$", head)
    if m:
        return ("alias", m.group(1), m.group(2).replace(" ", "")) if in_anonymous else None
    if head.startswith(("using ", "namespace ", "static_assert", "extern ", "friend ")):
        return None
    static = re.match(r"(?:\w+\s+)*static\b", head) is not None
    paren = split_top_level(head, "(")
    eq = split_top_level(head, "=")
    if paren >= 0 and (eq < 0 or paren < eq):
        m = re.search(r"(operator\s*\S+?|~?\w+)\s*$", head[:paren])
        if not m or not has_body or not (in_anonymous or static):
            return None  # a declaration only, or external linkage
        depth, j = 0, paren
        while j < len(head):
            depth += head[j] == "("
            depth -= head[j] == ")"
            j += 1
            if depth == 0:
                break
        params = re.sub(r"\s+", "", head[paren:j])
        return ("function", m.group(1), params)
    cut = min([k for k in (eq, split_top_level(head, "{"), split_top_level(head, "["), len(head)) if k >= 0])
    words = re.findall(r"\w+", head[:cut])
    if len(words) < 2:
        return None
    decl = head[:cut]
    star = decl.rfind("*")  # const char* p is a pointer to const, itself of external linkage
    const_object = re.search(r"\bconstexpr\b", decl) is not None or (
        re.search(r"\bconst\b", decl) is not None
        and (star < 0 or re.match(r"\s*const\b", decl[star + 1:]) is not None))
    internal = in_anonymous or static or (
        const_object and re.search(r"\b(inline|extern)\b", decl) is None)
    return ("variable", words[-1], "") if internal else None


def internal_names(path):
    """{(namespace path, kind, name, detail)} for the file, and its #define names."""
    code, macros = strip_code(Path(path).read_text(errors="replace"))
    found = set()
    scopes = []  # ("anon" | "ns:NAME" | "body") per open brace
    head = []
    body_head = None  # the declaration whose body is open, at namespace depth
    body_depth = 0
    for tok in re.finditer(r"[{};]|[^{};]+", code):
        t = tok.group(0)
        namespace_scope = all(s != "body" for s in scopes)
        if t == "{":
            text = "".join(head)
            if namespace_scope:
                m = re.search(r"\bnamespace\s*([\w:]*)\s*$", text)
                if m:
                    scopes.append("ns:" + m.group(1) if m.group(1) else "anon")
                    head = []
                    continue
                body_head, body_depth = text, len(scopes)
            scopes.append("body")
            head = [] if namespace_scope else head
            continue
        if t == "}":
            if scopes:
                scopes.pop()
            if body_head is not None and len(scopes) == body_depth:
                # A function or class body closed: its declaration is complete (a class's `;` follows).
                record(found, scopes, body_head, True)
                body_head = None
            head = []
            continue
        if t == ";":
            if namespace_scope:
                record(found, scopes, "".join(head), False)
            head = []
            continue
        head.append(t)
    return found, set(macros)


def record(found, scopes, head, has_body):
    if any(s == "body" for s in scopes):
        return
    key = declaration_key(head, has_body, "anon" in scopes)
    if key:
        found.add(("::".join(s[3:] if s.startswith("ns:") else "{anon}" for s in scopes),) + key)


def clashes(targets):
    """[(target, description, [files])] for the given {target: [files]}."""
    problems = []
    for target, files in sorted(targets.items()):
        by_name = collections.defaultdict(list)
        macros = collections.defaultdict(list)
        for f in files:
            names, defines = internal_names(f)
            for scope, kind, name, detail in names:
                by_name[(scope, kind, name)].append((detail, f))
            for d in defines:
                macros[d].append(f)
        for (scope, kind, name), uses in sorted(by_name.items()):
            if len(uses) < 2:
                continue
            if kind == "function":
                groups = collections.defaultdict(list)
                for detail, f in uses:
                    groups[detail].append(f)
                for detail, fs in groups.items():
                    if len(fs) > 1:
                        problems.append((target, f"function {scope}::{name}{detail}", fs))
            elif kind == "alias":
                if len({d for d, _ in uses}) > 1:
                    problems.append((target, f"alias {scope}::{name} (different types)", [f for _, f in uses]))
            else:
                problems.append((target, f"{kind} {scope}::{name}", [f for _, f in uses]))
        for d, fs in sorted(macros.items()):
            if len(fs) > 1:
                problems.append((target, f"macro {d}", fs))
    return problems


def read_targets(listing):
    targets = {}
    for line in Path(listing).read_text().splitlines():
        if not line.strip():
            continue
        target, _, files = line.partition("\t")
        srcs = sorted({f for f in files.split(";") if f.endswith(SOURCE_SUFFIXES) and Path(f).is_file()})
        if len(srcs) > 1:
            targets[target] = srcs
    return targets


def self_test():
    """The check on files that clash and files that do not (the check must be able to fail)."""
    a = """#include <x>
#define PTSIM_SHARED 1
namespace ptsim { namespace {
constexpr double kEps = 1e-9;  // "a comment; with { braces"
double gains_of(const int& x) { return x + 1.0; }
double overload(int) { return 0; }
struct Helper { int f() { return 1; } };
using Vec = double;
const char* text = "} namespace { static int no; ";
} }
namespace ptsim::io { static int file_static(int) { return 0; } constexpr int kShared = 2; }
"""
    b = """namespace ptsim {
namespace {
constexpr double kEps = 1e-9;
double gains_of(const int& x) {
  return x + 2.0;
}
double overload(double) { return 0; }
class Helper final {};
using Vec = float;
}  // namespace
}  // namespace ptsim
namespace ptsim::io { static int file_static(int) { return 1; } extern const int kShared; }
namespace other { namespace { constexpr double kEps = 2; } }
#define PTSIM_SHARED 2
"""
    with tempfile.TemporaryDirectory() as d:
        fa, fb = Path(d, "a.cpp"), Path(d, "b.cpp")
        fa.write_text(a)
        fb.write_text(b)
        got = sorted(p[1] for p in clashes({"t": [str(fa), str(fb)]}))
    expected = sorted([
        "variable ptsim::{anon}::kEps", "function ptsim::{anon}::gains_of(constint&x)",
        "type ptsim::{anon}::Helper", "alias ptsim::{anon}::Vec (different types)",
        "function ptsim::io::file_static(int)", "macro PTSIM_SHARED"])
    if got != expected:
        print("self-test FAILED\n  expected:", expected, "\n  got:     ", got)
        return 1
    print(f"self-test passed: the {len(expected)} clashes found, overloads and other scopes not")
    return 0


def main(argv):
    if argv[1:] == ["--self-test"]:
        return self_test()
    if len(argv) != 2:
        print(__doc__)
        return 2
    targets = read_targets(argv[1])
    problems = clashes(targets)
    for target, what, files in problems:
        print(f"{target}: {what} is defined in {len(files)} of its files, which a unity build "
              f"compiles together: " + ", ".join(files))
    if problems:
        print(f"{len(problems)} clash(es): give the names one definition in a shared header "
              "(e.g. engine/math/constants.hpp, tests/*/ support headers) or distinct names.")
        return 1
    print(f"no clashes in {len(targets)} targets, "
          f"{sum(len(v) for v in targets.values())} source files")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
