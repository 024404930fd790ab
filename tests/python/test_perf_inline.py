"""The profile folder (scripts/perf_inline.py) against independent tools: a small Rust program
built here with line tables, its function's address from `nm`, its inlined frames from
`addr2line`, and the source line the inlined function was written on."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import perf_inline as pi  # noqa: E402

PROGRAM = """\
#[inline(always)]
fn inner(x: f64) -> f64 {
    x * x.sin() + 1.0
}

#[inline(never)]
pub fn outer(v: &[f64]) -> f64 {
    v.iter().map(|&x| inner(x)).sum()
}

fn main() {
    let v: Vec<f64> = std::env::args().map(|a| a.len() as f64).collect();
    println!("{}", outer(&v));
}
"""
INNER_LINE = 3  # the line of `inner`'s body above

TOOLS = ["rustc", "nm", "readelf", "addr2line"]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        pytest.skip(f"needs {', '.join(missing)}")
    d = tmp_path_factory.mktemp("perf_inline")
    src = d / "demo.rs"
    src.write_text(PROGRAM)
    exe = d / "demo"
    build = ["rustc", "-C", "opt-level=2", "-C", "debuginfo=1", "--crate-name", "demo"]
    subprocess.run(build + [str(src), "-o", str(exe)], check=True, capture_output=True)
    nm = run(["nm", "-C", "-S", str(exe)])
    rows = (line.split() for line in nm.splitlines())
    addr, size = next((int(f[0], 16), int(f[1], 16)) for f in rows if f[-1] == "demo::outer")
    return exe, addr, size


def run(cmd, stdin=None):
    return subprocess.run(cmd, input=stdin, check=True, capture_output=True, text=True).stdout


def test_every_address_of_a_function_books_to_it_and_the_inlined_body_to_its_line(demo):
    exe, addr, size = demo
    addrs = list(range(addr, addr + size))
    out = run(["addr2line", "-a", "-f", "-i", "-C", "-e", str(exe)], "\n".join(map(hex, addrs)))
    chains = pi.parse_addr2line(out)
    assert sorted(chains) == addrs
    # The library's generic frames (Map::fold, Sum::sum) are inlined into `outer`; each of
    # its addresses is booked to it, not to them.
    booked = {pi.book(chains[a], "perf's name", "demo") for a in addrs}
    assert booked == {"demo::outer"}
    # Some of its instructions are `inner`'s body, on the line it was written on.
    inside = [pi.within(chains[a], "demo::inner", "demo") for a in addrs]
    inside = [k for k in inside if k is not None]
    assert inside, "inner was not inlined into outer"
    assert {f for f, _ in inside} == {"demo::inner"}
    assert any(loc.endswith(f"demo.rs:{INNER_LINE}") for _, loc in inside)


def test_a_sampled_address_maps_back_through_the_mapping_and_the_segments(demo):
    exe, addr, _ = demo
    segs = pi.parse_segments(run(["readelf", "-lW", str(exe)]))
    off, vaddr, fsize = next(s for s in segs if s[1] <= addr < s[1] + s[2])
    # Where the loader maps that segment: page-aligned, at a base of its choosing.
    base, page = 0x55D0_0000_0000, 0x1000
    start, pgoff = base + (vaddr & ~(page - 1)), off & ~(page - 1)
    size = fsize + (off - pgoff)
    line = f"PERF_RECORD_MMAP2 1/1: [{start:#x}({size:#x}) @ {pgoff:#x} fe:00 5 0]: r-xp {exe}"
    mapping = pi.parse_mmap(line)
    assert mapping == (str(exe), start, size, pgoff)
    ip = start + (addr - (vaddr & ~(page - 1)))
    assert pi.to_vaddr(ip, mapping, segs) == addr
    assert pi.to_vaddr(start - 1, mapping, segs) is None


def test_a_recorded_mapping_and_the_samples_outside_the_crate():
    # perf's record of a run of this project's binary and its text segment (readelf -lW),
    # with the address worked by hand: 0x563021d5c0a7 - 0x563021b6e000 + 0x203000 is file
    # offset 0x3f10a7, and the segment puts offset 0x2035d0 at 0x2045d0.
    m = pi.parse_mmap(
        "PERF_RECORD_MMAP2 8625/8625: [0x563021b6e000(0x628000) @ 0x203000 fe:00 5366144 0]: "
        "r-xp /work/bin/cc"
    )
    assert m == ("/work/bin/cc", 0x563021B6E000, 0x628000, 0x203000)
    segs = pi.parse_segments(
        "  LOAD  0x2035d0 0x00000000002045d0 0x00000000002045d0 0x626ea0 0x626ea0 R E 0x1000\n"
    )
    assert pi.to_vaddr(0x563021D5C0A7, m, segs) == 0x3F20A7
    # A sample in libm, and one whose address has no line record, keep perf's names.
    chains = {0x10: [("core::ops::FnMut::call_mut", "x.rs:1"), ("cc::stage::{{closure}}", "s.rs:9")]}
    samples = [(0x10, "call_mut"), (None, "__atan2"), (0x20, "cc::other"), (0x10, "call_mut")]
    counts = pi.fold(samples, chains, "cc")
    assert counts == {"cc::stage::{{closure}}": 2, "__atan2": 1, "cc::other": 1}
