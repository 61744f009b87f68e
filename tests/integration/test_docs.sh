#!/usr/bin/env bash
# The documentation works as written (README.md and docs/*.md):
#  - every ```sh runnable block runs with bash -e (every ```python runnable block with the project's
#    Python, build/pyenv: make pyenv) from a scratch copy of the repository layout (a temp
#    directory with symlinks to build/, scripts/, tests/, lcmtypes/, common/, docs/ and a copy of config/
#    as a fresh clone has it), so what the commands write (sim.lcm, runs/, config/mag_cal.json) lands
#    there and never in the repository; the blocks of one file run in order in one scratch directory,
#    each file in its own. A failure names the file, the line and the command.
#  - every relative link ([x](path), ![x](path), optional #anchor) resolves to a file in the repository,
#    and an anchor into a markdown file names one of its headings (GitHub's slugs);
#  - every docs/<name>.md#<anchor> named anywhere in the repository (code comments, scripts) exists;
#  - README.md stays under 300 lines.
# Plain ```sh blocks (hardware, root changes to the host, network) and ```text blocks are not run.
. "$(dirname "$0")/../lib/harness.sh"
cd "$H_ROOT"
DOCS=(README.md docs/*.md)

# ---- README length
n=$(wc -l <README.md)
[ "$n" -lt 300 ] || h_fail "README.md has $n lines: it must stay under 300 (move the detail into docs/)"

# ---- links and anchors; extract the runnable blocks
mkdir -p "$H_TMP/blocks"
python3 - "$H_ROOT" "$H_TMP/blocks" "${DOCS[@]}" >"$H_TMP/links.out" 2>&1 <<'PY' || h_fail "links: $(cat "$H_TMP/links.out")"
import os, re, sys

root, blockdir, docs = sys.argv[1], sys.argv[2], sys.argv[3:]
FENCE = re.compile(r"^\s{0,3}(```+|~~~+)\s*(.*)$")
LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1")
problems = []


def lines_outside_code(text, keep_code_spans=False):
    """(line number, line) of the lines outside fenced blocks, inline code removed unless kept."""
    fence = None
    for i, line in enumerate(text.split("\n"), 1):
        m = FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)[0] * 3
            continue
        if fence is not None:
            if m and m.group(1).startswith(fence) and not m.group(2):
                fence = None
            continue
        yield i, line if keep_code_spans else CODE_SPAN.sub("", line)


def slug(heading):
    """GitHub's anchor for a heading: the rendered text, lower case, punctuation other than - and _
    dropped, spaces to -."""
    t = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)   # links -> their text
    t = t.replace("`", "").replace("*", "")
    t = re.sub(r"<[^>]+>", "", t).strip().lower()
    t = "".join(c for c in t if c.isalnum() or c in " -_")
    return t.replace(" ", "-")


anchors_cache = {}


def anchors(path):
    if path not in anchors_cache:
        seen, out = {}, set()
        text = open(path, encoding="utf-8").read()
        for _, line in lines_outside_code(text, keep_code_spans=True):
            m = re.match(r"^\s{0,3}#{1,6}\s+(.*?)\s*#*\s*$", line)
            if not m:
                continue
            s = slug(m.group(1))
            k = seen.get(s, 0)
            seen[s] = k + 1
            out.add(s if k == 0 else "%s-%d" % (s, k))
        anchors_cache[path] = out
    return anchors_cache[path]


def check_target(src, lineno, target):
    if re.match(r"^[a-z][a-z0-9+.-]*:", target):   # http:, https:, mailto:
        return
    path, _, anchor = target.partition("#")
    full = os.path.normpath(os.path.join(os.path.dirname(os.path.join(root, src)), path)) if path \
        else os.path.join(root, src)
    rel = os.path.relpath(full, root)
    if rel.startswith(".."):
        problems.append("%s:%d: link %s points outside the repository" % (src, lineno, target))
        return
    if not os.path.exists(full):
        problems.append("%s:%d: link %s: no such file %s" % (src, lineno, target, rel))
        return
    if anchor:
        if not full.endswith(".md"):
            problems.append("%s:%d: link %s: an anchor into a file that is not markdown" % (src, lineno, target))
        elif anchor not in anchors(full):
            problems.append("%s:%d: link %s: %s has no heading with the anchor #%s" % (src, lineno, target, rel, anchor))


nblocks = 0
for doc in docs:
    text = open(os.path.join(root, doc), encoding="utf-8").read()
    for lineno, line in lines_outside_code(text):
        for m in LINK.finditer(line):
            check_target(doc, lineno, m.group(1))
    # the runnable blocks: their lines, and for each line the first line of its command (continuations)
    lines, k, block = text.split("\n"), 0, None
    while k < len(lines):
        m = FENCE.match(lines[k])
        if m:
            fence, info, start = m.group(1), m.group(2).strip(), k + 1
            k += 1
            body = []
            while k < len(lines) and not (FENCE.match(lines[k]) and lines[k].strip().startswith(fence)
                                          and not FENCE.match(lines[k]).group(2)):
                body.append(lines[k])
                k += 1
            if k == len(lines):
                problems.append("%s:%d: fenced block never closed" % (doc, start))
            if info in ("sh runnable", "python runnable"):
                nblocks += 1
                name = "%03d" % nblocks
                with open(os.path.join(blockdir, name + (".sh" if info[0] == "s" else ".py")), "w") as f:
                    f.write("\n".join(body) + "\n")
                first, cont = [], False
                for j, b in enumerate(body):
                    first.append(first[-1] if cont else start + 1 + j)
                    cont = b.rstrip().endswith("\\")
                with open(os.path.join(blockdir, name + ".map"), "w") as f:
                    f.write("%s\n%d\n" % (doc, start) + "".join("%d\n" % x for x in first))
            elif "runnable" in info:
                problems.append("%s:%d: info string %r: a runnable block is exactly ```sh runnable or "
                                "```python runnable" % (doc, start, info))
        k += 1

# docs/<name>.md#<anchor> named anywhere in the repository (comments in code, scripts, configs)
REF = re.compile(r"docs/([A-Za-z0-9_.-]+\.md)#([A-Za-z0-9_-]+)")
for d, dirs, files in os.walk(root):
    dirs[:] = [x for x in dirs if not (x.startswith(".") or x.startswith("build") or x == "runs")]
    for fn in files:
        p = os.path.join(d, fn)
        try:
            with open(p, encoding="utf-8") as f:
                text = f.read(1 << 20)
        except (UnicodeDecodeError, OSError):
            continue
        for i, line in enumerate(text.split("\n"), 1):
            for m in REF.finditer(line):
                target = os.path.join(root, "docs", m.group(1))
                rel = os.path.relpath(p, root)
                if not os.path.exists(target):
                    problems.append("%s:%d: docs/%s does not exist" % (rel, i, m.group(1)))
                elif m.group(2) not in anchors(target):
                    problems.append("%s:%d: docs/%s has no heading with the anchor #%s" % (rel, i, m.group(1), m.group(2)))

if problems:
    print("\n".join(problems))
    sys.exit(1)
print("%d runnable blocks" % nblocks)
PY
cat "$H_TMP/links.out"

# ---- the runnable blocks
mk_scratch() { # DIR: the layout of a fresh clone, build/ being this build
    local d=$1 x
    mkdir -p "$d"
    ln -s "$H_BUILD" "$d/build"
    for x in scripts tests lcmtypes common docs; do ln -s "$H_ROOT/$x" "$d/$x"; done
    cp -r "$H_ROOT/config" "$d/config"
    rm -f "$d"/config/mag_cal.json* "$d"/config/.mag_cal.json.tmp-* # per-sensor, not in a clone
}
new_files() { # what appeared at the repository's top level or in config/ that a command may have written
    comm -13 "$H_TMP/before" <(ls -A "$H_ROOT" "$H_ROOT/config" 2>/dev/null | sort) |
        grep -E '(\.lcm|\.json|\.csv|\.png|\.bak|^runs)$' || true
}
ls -A "$H_ROOT" "$H_ROOT/config" 2>/dev/null | sort >"$H_TMP/before"

declare -A scratch=()
count=0
PY=$H_BUILD/pyenv/bin/python
for map in "$H_TMP"/blocks/*.map; do
    [ -e "$map" ] || break
    b=${map%.map}
    doc=$(sed -n 1p "$b.map")
    start=$(sed -n 2p "$b.map")
    if [ -z "${scratch[$doc]:-}" ]; then
        scratch[$doc]=$H_TMP/scratch/${doc//\//_}
        mk_scratch "${scratch[$doc]}"
    fi
    t0=$(date +%s.%N)
    if [ -e "$b.py" ]; then
        [ -x "$PY" ] || h_fail "$doc:$start: a python runnable block, and no $PY (make pyenv; make deps makes it)"
        (cd "${scratch[$doc]}" && timeout --kill-after=5 120 "$PY" "$b.py") >"$b.log" 2>&1
    else
        # line 1 is the trap, the block's lines follow
        { echo "trap 'echo \"docs-test-failed \$LINENO \$BASH_COMMAND\" >&2' ERR"; cat "$b.sh"; } >"$b.run"
        (cd "${scratch[$doc]}" && env -u AHRSLAB_BUILD timeout --kill-after=5 120 bash -e "$b.run") >"$b.log" 2>&1
    fi
    rc=$?
    dt=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
    count=$((count + 1))
    if [ $rc -ne 0 ]; then
        fail=$(grep -a '^docs-test-failed ' "$b.log" | tail -n 1)
        if [ -n "$fail" ]; then
            read -r _ lno cmd <<<"$fail"
            line=$(sed -n "$((lno + 1))p" "$b.map")
            h_fail "$doc:$line: '$cmd' failed (exit $rc) in the runnable block at line $start; output:
$(grep -av '^docs-test-failed ' "$b.log" | tail -n 30)"
        fi
        [ $rc -eq 124 ] && h_fail "$doc:$start: the runnable block timed out (120 s); output:
$(tail -n 30 "$b.log")"
        h_fail "$doc:$start: the runnable block failed (exit $rc); output:
$(tail -n 30 "$b.log")"
    fi
    echo "ok  $doc:$start  ${dt}s"
    stray=$(new_files)
    [ -z "$stray" ] && continue
    h_fail "$doc:$start: the runnable block wrote into the repository: $stray"
done
h_assert "$count" -gt 0 "runnable blocks found"
h_pass
