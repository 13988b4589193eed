#!/usr/bin/env python3
"""Lists C++ functions longer than a limit (default 150 lines, signature to closing brace).

Usage: scripts/long_functions.py [--max N] PATH...   (directories: their .cpp/.hpp/.h files)
Prints "file:line: name: N lines" for each and exits 1 when there is one, 0 otherwise.

A small brace-matching parser, no compiler: comments, string and character literals and
preprocessor lines are blanked first; a brace opened at namespace or class scope whose text
before it (since the last ';', '{' or '}') holds a parameter list is a function body, and
everything until its matching brace (lambdas, local classes) belongs to it. Brace
initialisers (`= {`) and namespace / class / enum bodies are not functions; the lines of a
brace initialiser inside a function (a data table, assigned or returned) do not count towards
its length.
"""
import argparse
import pathlib
import re
import sys

EXTENSIONS = {".cpp", ".hpp", ".h", ".cc", ".hh"}


def blank(text):
    """Text with comments, literals and preprocessor lines replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)
    line_start = True
    while i < n:
        c = text[i]
        if line_start and c == "#":  # a preprocessor line, with its continuations
            j = i
            while j < n and text[j] != "\n":
                if text[j] == "\\" and j + 1 < n and text[j + 1] == "\n":
                    out.append(" \n")
                    j += 2
                    continue
                out.append(" ")
                j += 1
            i = j
            continue
        if c == "/" and i + 1 < n and text[i + 1] == "/":
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
            continue
        if c == "/" and i + 1 < n and text[i + 1] == "*":
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
            continue
        m = re.match(r'R"([^(\s]*)\(', text[i:i + 20]) if c == "R" else None
        if m and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            end = text.find(")" + m.group(1) + '"', i)
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
            continue
        if c in "\"'":
            if c == "'" and i > 0 and text[i - 1].isalnum():  # a digit separator (1'000)
                out.append(" ")
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(c + re.sub(r"[^\n]", " ", text[i + 1:j - 1]) + c if j - i >= 2 else " ")
            i = j
            continue
        out.append(c)
        line_start = c == "\n" or (line_start and c in " \t")
        i += 1
    return "".join(out)


SCOPE_RE = re.compile(r"^(template\s*<.*>\s*)?(namespace|extern|class|struct|union|enum)\b", re.S)


def classify(header):
    """'scope' (namespace, class, enum), 'function' or 'other' for the text before a '{'."""
    h = header.strip()
    h = re.sub(r"^(public|private|protected)\s*:\s*", "", h)
    if not h or SCOPE_RE.match(h):
        return "scope" if h else "other"
    if h.endswith("=") or "(" not in h:
        return "other"
    return "function"


def functions(text):
    """(name, first line, last line, lines of data) of every function body in `text` (blanked).

    Lines of data: those of the function's brace initialisers (`= {` spanning lines: a table
    of constants), which do not count towards its length."""
    found = []
    stack = []  # per open brace: [kind, start line, name, data lines]
    start = 0  # where the current header begins
    line = 1
    header_line = 1
    for i, c in enumerate(text):
        if c == "\n":
            line += 1
            continue
        if c == "{":
            if not stack or stack[-1][0] == "scope":
                header = text[start:i]
                kind = classify(header)
                name = ""
                first = line
                if kind == "function":
                    paren = header.find("(")
                    words = re.findall(r"[~\w:<>]+", header[:paren])
                    name = words[-1] if words else "?"
                    first = header_line + header[: len(header) - len(header.lstrip())].count("\n")
                stack.append([kind, first, name, 0])
            else:
                before = text[:i].rstrip()
                in_data = any(e[0] == "data" for e in stack)
                # a table: a brace initialiser assigned (`= {`) or returned (`return {`)
                is_table = before.endswith("=") or re.search(r"\breturn$", before) is not None
                kind = "data" if is_table and not in_data and stack[-1][0] != "other" else "inner"
                stack.append([kind, line, "", 0])
            start = i + 1
            header_line = line
        elif c == "}":
            if stack:
                kind, first, name, data = stack.pop()
                if kind == "function":
                    found.append((name, first, line, data))
                elif kind == "data":
                    for e in reversed(stack):
                        if e[0] == "function":
                            e[3] += line - first
                            break
            start = i + 1
            header_line = line
        elif c == ";":
            if not stack or stack[-1][0] == "scope":
                start = i + 1
                header_line = line
    return found


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max", type=int, default=150, help="longest allowed function, lines (default 150)")
    ap.add_argument("paths", nargs="+")
    a = ap.parse_args()
    files = []
    for p in map(pathlib.Path, a.paths):
        if p.is_dir():
            files += sorted(f for f in p.rglob("*") if f.suffix in EXTENSIONS and f.is_file())
        elif p.is_file():
            files.append(p)
        else:
            print(f"long_functions: no such file or directory: {p}", file=sys.stderr)
            return 2
    long = []
    for f in files:
        for name, first, last, data in functions(blank(f.read_text(errors="replace"))):
            if last - first + 1 - data > a.max:
                long.append((f, first, name, last - first + 1 - data))
    for f, first, name, n in long:
        print(f"{f}:{first}: {name}: {n} lines")
    print(f"long_functions: {len(files)} files, {len(long)} functions over {a.max} lines")
    return 1 if long else 0


if __name__ == "__main__":
    sys.exit(main())
