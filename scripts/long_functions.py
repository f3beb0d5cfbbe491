#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Lists the functions longer than a bound (default 80 lines) in C++ sources:
#   python3 scripts/long_functions.py [--max 80] $(git ls-files 'core/*.cpp' 'service/*.cpp')
# A reader's aid, not a parser: braces are counted outside comments and string literals, and a
# block opened at namespace level after a ')' counts as a function (classes and namespaces do
# not). Functions long by design say so beside them (e.g. the CLI's option declarations).
import re
import sys


def strip_literals(s):
    s = re.sub(r'"(\\.|[^"\\])*"', '""', s)
    return re.sub(r"'(\\.|[^'\\])*'", "''", s)


def long_functions(path, bound):
    lines = open(path, encoding="utf-8").read().split("\n")
    stack = []  # (kind, first line) per open brace: ns, cls, fn or other
    prev = ""
    in_comment = False
    for i, line in enumerate(lines):
        s = line
        if in_comment:
            if "*/" not in s:
                continue
            s, in_comment = s.split("*/", 1)[1], False
        s = re.sub(r"/\*.*?\*/", "", s)
        if "/*" in s:
            s, in_comment = s.split("/*")[0], True
        s = strip_literals(re.sub(r"//.*", "", s))
        for ch in s:
            if ch == "{":
                head = prev[-200:] + s.split("{")[0]
                if any(kind == "fn" for kind, _ in stack):
                    kind = "other"
                elif re.search(r"\bnamespace\b[^;{]*$", head):
                    kind = "ns"
                elif re.search(r"\b(struct|class|enum|union)\b", prev[-200:]) and ")" not in prev[-60:]:
                    kind = "cls"
                else:
                    kind = "fn"
                stack.append((kind, i))
                prev = ""
            elif ch == "}":
                if stack:
                    kind, first = stack.pop()
                    if kind == "fn" and i - first + 1 > bound:
                        yield first + 1, i - first + 1, lines[first].strip()[:80]
                prev = ""
            elif ch == ";":
                prev = ""
            else:
                prev += ch
        prev += " "


def main(argv):
    bound = 80
    if len(argv) > 1 and argv[0] == "--max":
        bound, argv = int(argv[1]), argv[2:]
    for path in argv:
        for line, length, text in long_functions(path, bound):
            print(f"{path}:{line}: {length} lines: {text}")


if __name__ == "__main__":
    main(sys.argv[1:])
