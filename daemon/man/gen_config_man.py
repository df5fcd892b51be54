#!/usr/bin/env python3
"""gaitd.toml(5) from docs/CONFIGURATION.md, where every key, default and range is written (the
[pipeline] tables there are generated from daemon/config/settings.cpp, the table the loader reads by).

    gen_config_man.py CONFIGURATION.md RELEASE > gaitd.toml.5

Markdown as the document uses it: #/##/### headings, paragraphs, `- ` lists, ``` blocks, tables
(| key | type | unit | default | allowed | meaning |, unit optional, one .TP entry per row), `code`,
**bold**, *italic*, [text](link), <!-- comments --> on a line of their own (left out). Anything else
passes through as text. Standard library only."""

import re
import sys


def escape(text):
    """Text as roff: backslash, '-', and every non-ASCII character as \\[uXXXX] (no preconv needed)."""
    out = []
    for ch in text:
        if ch == "\\":
            out.append("\\e")
        elif ch == "-":
            out.append("\\-")
        elif ord(ch) > 127:
            out.append("\\[u%04X]" % ord(ch))
        else:
            out.append(ch)
    return "".join(out)


def inline(text):
    """Markdown inline markup to roff font changes; the text between is escaped."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    out, pos = [], 0
    for m in re.finditer(r"`([^`]*)`|\*\*([^*]+)\*\*|\*([^*\s][^*]*)\*", text):
        out.append(escape(text[pos:m.start()]))
        if m.group(1) is not None:
            out.append("\\fB" + escape(m.group(1)) + "\\fR")
        elif m.group(2) is not None:
            out.append("\\fB" + escape(m.group(2)) + "\\fR")
        else:
            out.append("\\fI" + escape(m.group(3)) + "\\fR")
        pos = m.end()
    out.append(escape(text[pos:]))
    line = "".join(out)
    # A line starting with '.' or "'" would be a request.
    return "\\&" + line if line[:1] in (".", "'") else line


def cells(row):
    parts = [c.strip() for c in row.strip().strip("|").split("|")]
    return parts


def table(rows, out):
    header = [c.lower() for c in cells(rows[0])]
    for row in rows[2:]:
        values = dict(zip(header, cells(row)))
        key = values.get("key") or cells(row)[0]
        out.append(".TP")
        out.append(inline(key))
        facts = []
        if values.get("type"):
            facts.append(values["type"])
        if values.get("unit"):
            facts.append("unit " + values["unit"])
        if values.get("default"):
            facts.append("default " + values["default"])
        if values.get("allowed"):
            facts.append("allowed: " + values["allowed"])
        if facts:
            out.append(inline("(" + "; ".join(facts) + ")"))
            out.append(".br")
        rest = [v for k, v in values.items() if k not in ("key", "type", "unit", "default", "allowed") and v]
        out.append(inline(" ".join(rest)))


def convert(markdown, release):
    out = ['.\\" Generated from docs/CONFIGURATION.md by daemon/man/gen_config_man.py; do not edit.',
           '.TH GAITD.TOML 5 "" "gaitd %s" "gaitd manual"' % release,
           ".SH NAME", "gaitd.toml \\- configuration of \\fBgaitd\\fR(8)",
           ".SH SYNOPSIS", ".I /etc/gaitd/gaitd.toml", ".br", "gaitd \\-\\-config \\fIFILE\\fR"]
    lines = markdown.splitlines()
    i, started = 0, False
    paragraph = []

    def flush():
        if paragraph:
            out.append(".PP")
            out.append(inline(" ".join(paragraph)))
            paragraph.clear()

    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            flush()
            out.append(".PP")
            out.append(".nf")
            i += 1
            while i < len(lines) and not lines[i].startswith("```"):
                out.append("\\&" + escape(lines[i]))
                i += 1
            out.append(".fi")
        elif line.startswith("#"):
            flush()
            level = len(line) - len(line.lstrip("#"))
            title = line.lstrip("#").strip()
            if level == 1:
                out.append(".SH DESCRIPTION")
            else:
                out.append('%s "%s"' % (".SH" if level == 2 else ".SS", inline(title).replace('"', "")))
            started = True
        elif line.startswith("<!--") and line.rstrip().endswith("-->"):
            pass
        elif line.startswith("|"):
            flush()
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(lines[i])
                i += 1
            table(rows, out)
            continue
        elif line.startswith("- "):
            flush()
            item = [line[2:]]
            while i + 1 < len(lines) and lines[i + 1].startswith("  ") and lines[i + 1].strip():
                i += 1
                item.append(lines[i].strip())
            out.append(".IP \\(bu 2")
            out.append(inline(" ".join(item)))
        elif not line.strip():
            flush()
        elif started:
            paragraph.append(line.strip())
        i += 1
    flush()
    out += [".SH SEE ALSO", ".BR gaitd (8),", ".BR gaitctl (1)."]
    return "\n".join(out) + "\n"


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    with open(argv[1], encoding="utf-8") as f:
        sys.stdout.write(convert(f.read(), argv[2]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
