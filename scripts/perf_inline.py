#!/usr/bin/env python3
"""Folds a flat perf profile onto the source's inlined frames, so that a sample in a generic
frame (`<&F as FnMut>::call_mut`, `Map::fold`, `LocalKey::with`) is booked to the project's
code inlined into it: a parallel stage's closure, named by the line tables that the release
profile keeps (`debug = 1`). No call graphs are needed, so the profile can be taken at low
cost over a whole run (`perf record -F 97 -p PID -o FILE.data`).

    python3 scripts/perf_inline.py FILE.data [--binary PATH] [--crate conecrusher] [--top 15]
        [--within NAME]

Each sample's address is mapped to the binary's virtual address through its mapping (perf's
MMAP2 record) and its program headers, and `addr2line -i` gives its chain of inlined frames,
innermost first. The sample is booked to the outermost frame in the crate, or to the frame
perf named where no frame is in the crate (libm, libc, the kernel). `--within NAME` breaks the
samples whose chain has a frame ending in NAME down by the innermost frame in the crate and
its line. Shares are of all the profile's samples. Approximations: a sample is booked to one
frame (there is no call graph above the non-inlined function), and an address with no line
record is booked as perf named it.
"""
import argparse
import collections
import re
import subprocess
import sys

# `[start(size) @ offset ...]: perms path` of an executable mapping.
MMAP = re.compile(
    r"PERF_RECORD_MMAP2? .*\[0x([0-9a-f]+)\(0x([0-9a-f]+)\) @ (0x[0-9a-f]+|0)[ \]]"
    r".*?:\s+\S*x\S*\s+(\S+)$"
)
SAMPLE = re.compile(r"^\s*([0-9a-f]+)\s+(.*?)\s+\((.*)\)$")


def parse_mmap(line):
    """(path, start, size, file offset) of an executable mapping in `perf script
    --show-mmap-events` output, or None."""
    m = MMAP.search(line.strip())
    if not m:
        return None
    return m.group(4), int(m.group(1), 16), int(m.group(2), 16), int(m.group(3), 16)


def parse_segments(readelf_text):
    """The LOAD segments of `readelf -lW` output: (file offset, virtual address, file size)."""
    segs = []
    for line in readelf_text.splitlines():
        f = line.split()
        if f and f[0] == "LOAD":
            segs.append((int(f[1], 16), int(f[2], 16), int(f[4], 16)))
    return segs


def to_vaddr(ip, mapping, segments):
    """The binary's virtual address of a sampled instruction pointer, or None where the
    address is outside the mapping or its segments."""
    _, start, size, pgoff = mapping
    if not start <= ip < start + size:
        return None
    off = ip - start + pgoff
    for s_off, s_vaddr, s_size in segments:
        if s_off <= off < s_off + s_size:
            return off - s_off + s_vaddr
    return None


def parse_addr2line(text):
    """`addr2line -a -f -i -C` output as {address: [(function, location), ..]}, innermost
    frame first."""
    chains, cur = {}, None
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if re.fullmatch(r"0x[0-9a-f]+", line):
            cur = chains.setdefault(int(line, 16), [])
            i += 1
            continue
        loc = lines[i + 1] if i + 1 < len(lines) else "??:0"
        if cur is not None:
            cur.append((line, loc))
        i += 2
    return chains


def in_crate(func, crate):
    """Whether a demangled frame name is the crate's (its own or a generic instantiated there)."""
    return crate + "::" in func


def source(loc):
    """`file:line` of an addr2line location, from the source folder down."""
    return loc.split(" ")[0].split("/src/")[-1]


def book(chain, perf_name, crate):
    """The frame a sample is booked to: the outermost frame in the crate, else perf's name."""
    return next((f for f, _ in reversed(chain or []) if in_crate(f, crate)), perf_name)


def within(chain, name, crate):
    """(innermost frame in the crate, its source line) where the chain has a frame ending in
    `name`, else None; the innermost frame where none is the crate's."""
    if not chain or not any(f.endswith(name) for f, _ in chain):
        return None
    func, loc = next(((f, l) for f, l in chain if in_crate(f, crate)), chain[0])
    return func, source(loc)


def fold(samples, chains, crate, name=None):
    """Counts of the samples [(vaddr or None, perf's name)] per booked frame (or, with `name`,
    per (frame, line) within `name`)."""
    counts = collections.Counter()
    for vaddr, perf_name in samples:
        chain = chains.get(vaddr) if vaddr is not None else None
        if name is None:
            counts[book(chain, perf_name, crate)] += 1
        else:
            key = within(chain, name, crate)
            if key is not None:
                counts[key] += 1
    return counts


def run(cmd, stdin=None):
    try:
        r = subprocess.run(cmd, input=stdin, capture_output=True, text=True, check=False)
    except FileNotFoundError:
        sys.exit(f"perf_inline: {cmd[0]} is not installed")
    if r.returncode != 0:
        sys.exit(f"perf_inline: {' '.join(cmd[:3])} failed: {r.stderr.strip()[:300]}")
    return r.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", help="perf.data file")
    ap.add_argument(
        "--binary",
        help="the profiled binary (default: the executable mapping with the most samples)",
    )
    ap.add_argument("--crate", default="conecrusher", help="the crate samples are booked to")
    ap.add_argument("--top", type=int, default=15, help="rows to print")
    ap.add_argument(
        "--within",
        help="break down the samples whose inline chain has a frame ending in this name",
    )
    a = ap.parse_args()
    text = run(["perf", "script", "-i", a.data, "--show-mmap-events", "-F", "ip,sym,dso"])
    maps, raw = {}, []
    for line in text.splitlines():
        if "PERF_RECORD_MMAP" in line:
            m = parse_mmap(line)
            if m:
                maps.setdefault(m[0], m)
            continue
        s = SAMPLE.match(line)
        if s:
            raw.append((int(s.group(1), 16), s.group(2), s.group(3)))
    if not raw:
        sys.exit(f"perf_inline: no samples in {a.data}")
    mapped = collections.Counter(d for _, _, d in raw if d in maps).most_common(1)
    binary = a.binary or (mapped[0][0] if mapped else None)
    if binary not in maps:
        sys.exit(f"perf_inline: {binary} has no executable mapping in {a.data}")
    segments = parse_segments(run(["readelf", "-lW", binary]))
    samples = [
        (to_vaddr(ip, maps[binary], segments) if dso == binary else None, sym)
        for ip, sym, dso in raw
    ]
    addrs = "\n".join(hex(v) for v in sorted({v for v, _ in samples if v is not None}))
    chains = parse_addr2line(run(["addr2line", "-a", "-f", "-i", "-C", "-e", binary], addrs))
    counts = fold(samples, chains, a.crate, a.within)
    total = len(samples)
    head = f"{total} samples; {binary}"
    if a.within:
        shown = sum(counts.values())
        head += f"; {shown} ({100 * shown / total:.1f} %) within {a.within}"
    print(head)
    print("| share of all samples | samples | frame |\n|---|---|---|")
    for key, n in counts.most_common(a.top):
        label = key if isinstance(key, str) else f"{key[0]} ({key[1]})"
        print(f"| {100 * n / total:.1f} % | {n} | `{label}` |")


if __name__ == "__main__":
    main()
