#!/usr/bin/env python3
"""Where the lockstep kernel spends its wall time, by source function and line.

The kernel is one function after inlining, so `perf report` puts nearly all its samples
on `block_avx512` (or `block_avx2`). This script maps every sampled address back through
its chain of inlined frames (`addr2line -i`) and charges it to the innermost frame in the
project's sources that is not an operator of a lane vector (`V`, `CV`: their `impl` blocks
and the `macro_rules!` that writes them; one line each, used everywhere). A frame is named
by the function that holds it (addr2line names the innermost one only by its symbol, so
that one is read from the source: the last `fn` above its line).

    perf record -e cpu-clock -F 20000 -o perf.data \\
        taskset -c 0 target/release/examples/batch 60 5
    scripts/profile-inline.py perf.data target/release/examples/batch [SYMBOL] [--lines]

SYMBOL (default `block_avx`) picks the sampled functions by a part of their name;
`--lines` adds the top source lines to the table of functions. Shares are of all samples.
Needs perf, nm and addr2line (binutils); the binary must have debug information (the
release profile keeps it).
"""
import collections
import re
import subprocess
import sys


def run(*cmd):
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


def main():
    args = [a for a in sys.argv[1:] if not a.startswith('--')]
    lines = '--lines' in sys.argv[1:]
    if len(args) < 2:
        sys.exit(__doc__)
    data, binary = args[0], args[1]
    pick = args[2] if len(args) > 2 else 'block_avx'
    # Symbol addresses in the binary, by mangled and by demangled name (perf may print either).
    addr = {}
    for plain, dem in zip(run('nm', binary).splitlines(), run('nm', '-C', binary).splitlines()):
        p, q = plain.split(), dem.split(None, 2)
        if len(p) == 3 and len(q) == 3:
            addr.setdefault(p[2], int(p[0], 16))
            addr.setdefault(q[2], int(p[0], 16))
    # Samples as symbol + offset (the binary is position-independent).
    hits, total = collections.Counter(), 0
    for line in run('perf', 'script', '-i', data, '-F', 'ip,sym,symoff', '-G').splitlines():
        parts = line.split(None, 1)
        if not parts:
            continue
        total += 1
        if len(parts) == 2 and pick in parts[1]:
            sym, _, off = parts[1].rpartition('+0x')
            if sym in addr:
                hits[addr[sym] + int(off, 16)] += 1
    if not hits:
        sys.exit(f'no samples in a function whose name holds {pick!r}')
    # Inline chains, innermost frame first: an address line, then (function, file:line) pairs.
    out = run('addr2line', '-i', '-f', '-C', '-a', '-e', binary, *[hex(a) for a in hits]).splitlines()
    chains, cur, i = {}, None, 0
    while i < len(out):
        if out[i].startswith('0x'):
            cur = int(out[i], 16)
            chains[cur] = []
            i += 1
            continue
        chains[cur].append((out[i], out[i + 1].split(' ')[0] if i + 1 < len(out) else '?'))
        i += 2

    lane_ops, sources = {}, {}

    def source(path):
        if path not in sources:
            try:
                sources[path] = open(path).read().splitlines()
            except OSError:
                sources[path] = []
        return sources[path]

    def enclosing_fn(path, line):
        """The name of the last `fn` declared at or above path:line (for frame 0)."""
        for src in reversed(source(path)[:line]):
            m = re.match(r'\s*(?:pub(?:\([a-z]+\))?\s+)?(?:unsafe\s+)?fn\s+(\w+)', src)
            if m:
                return m.group(1)
        return '?'

    def in_lane_op(path, line):
        """True when path:line is inside a lane vector's impl block or operator macro."""
        if path not in lane_ops:
            spans, start = [], None
            for n, src in enumerate(source(path), 1):
                head = src.startswith('macro_rules!') or (
                    src.startswith('impl') and re.search(r'\bC?V\s*\{$', src))
                if start is None and head:
                    start = n
                elif start is not None and src == '}':
                    spans.append((start, n))
                    start = None
            lane_ops[path] = spans
        return any(a <= line <= b for a, b in lane_ops[path])

    def charge(chain):
        # Frame k's location lies in the function named by frame k, but frame 0 is named by
        # the symbol, so its function is read from the source.
        for k, (func, loc) in enumerate(chain):
            path, _, line = loc.rpartition(':')
            if '/rustc/' in path or '/.cargo/' in path or not line.isdigit():
                continue
            if in_lane_op(path, int(line)):
                continue
            name = func.split('::')[-1] if k > 0 else enclosing_fn(path, int(line))
            return name, path.rsplit('/', 1)[-1] + ':' + line
        return ('?', '?')

    by_fn, by_line = collections.Counter(), collections.Counter()
    for a, n in hits.items():
        func, loc = charge(chains.get(a, []))
        by_fn[func] += n
        by_line[f'{loc} {func}'] += n
    print(f'{total} samples, {sum(hits.values())} in {pick!r} '
          f'({100 * sum(hits.values()) / total:.1f} %)')
    for func, n in by_fn.most_common(25):
        print(f'{100 * n / total:6.2f} %  {func}')
    if lines:
        print()
        for loc, n in by_line.most_common(40):
            print(f'{100 * n / total:6.2f} %  {loc}')


if __name__ == '__main__':
    main()
