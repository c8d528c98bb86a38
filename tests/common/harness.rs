//! A mutation fuzzer for every reader and the scene, TF and `.npy` parsers, on
//! stable Rust: seed files from `formats.rs`, mutated as a hostile user would
//! (byte flips, truncations, huge, negative and non-finite numbers, duplicated
//! and deleted lines, random bytes), each case parsed in-process. A case fails
//! when it panics, runs past the hang limit, allocates more than a small multiple
//! of its input, or is refused with anything but a clear exit-2 error naming the
//! file; an accepted mesh is rendered on the reference path, and every value it
//! produces must be finite.
//!
//! Used by `tests/fuzz.rs` (a bounded run in the suite) and `examples/fuzz.rs`
//! (`tools/fuzz.sh N`: N cases per target, a report).
#![allow(dead_code)]

use super::formats::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The allocator of a fuzzing binary: counts live bytes and their peak.
pub struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts sizes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        // SAFETY: the caller's layout goes to the system allocator as it is.
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = LIVE.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: as above; `p` came from `alloc` with this layout.
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
    }
}

/// Peak bytes above the live bytes at the start of the case.
fn measure<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let r = f();
    (r, PEAK.load(Ordering::Relaxed).saturating_sub(base))
}

/// A small deterministic generator (xorshift64*).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Numbers a hostile file holds where a count, an index or a value should be.
const NASTY: &[&str] = &[
    "0",
    "-1",
    "-2147483648",
    "2147483647",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "9223372036854775807",
    "-9223372036854775808",
    "1e308",
    "-1e308",
    "1e38",
    "1e-300",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e10",
    "99999999999",
    "0.0",
    "3",
];

/// One mutation of `data`.
pub fn mutate(data: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut d = data.to_vec();
    for _ in 0..1 + rng.below(3) {
        if d.is_empty() {
            d.push(rng.next() as u8);
            continue;
        }
        match rng.below(9) {
            0 => {
                let i = rng.below(d.len());
                d[i] ^= 1 << rng.below(8);
            }
            1 => {
                let i = rng.below(d.len());
                d[i] = rng.next() as u8;
            }
            2 => d.truncate(rng.below(d.len())),
            3 | 4 => {
                // Replace a number (a run of digits, signs, dots, e) by a nasty one.
                let starts: Vec<usize> = (0..d.len())
                    .filter(|&i| {
                        d[i].is_ascii_digit() && (i == 0 || !d[i - 1].is_ascii_alphanumeric())
                    })
                    .collect();
                if starts.is_empty() {
                    continue;
                }
                let s = starts[rng.below(starts.len())];
                let mut e = s;
                while e < d.len() && (d[e].is_ascii_digit() || b".eE+-".contains(&d[e])) {
                    e += 1;
                }
                let n = NASTY[rng.below(NASTY.len())].as_bytes();
                d.splice(s..e, n.iter().copied());
            }
            5 => {
                // Duplicate a line.
                let lines = line_starts(&d);
                let k = rng.below(lines.len());
                let (a, b) = (lines[k], lines.get(k + 1).copied().unwrap_or(d.len()));
                let dup = d[a..b].to_vec();
                d.splice(a..a, dup);
            }
            6 => {
                // Delete a line.
                let lines = line_starts(&d);
                let k = rng.below(lines.len());
                let (a, b) = (lines[k], lines.get(k + 1).copied().unwrap_or(d.len()));
                d.drain(a..b);
            }
            7 => {
                // Random bytes inserted.
                let i = rng.below(d.len() + 1);
                let n = 1 + rng.below(16);
                let junk: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
                d.splice(i..i, junk);
            }
            _ => {
                // A 4- or 8-byte field set to a huge or negative binary value.
                if d.len() < 8 {
                    continue;
                }
                let i = rng.below(d.len() - 8);
                let v: [u8; 8] = match rng.below(4) {
                    0 => u64::MAX.to_le_bytes(),
                    1 => (i32::MAX as u64).to_be_bytes(),
                    2 => f64::NAN.to_le_bytes(),
                    _ => 0x7FFF_FFF0u64.to_be_bytes(),
                };
                let w = if rng.below(2) == 0 { 4 } else { 8 };
                d[i..i + w].copy_from_slice(&v[8 - w..]);
            }
        }
    }
    d
}

fn line_starts(d: &[u8]) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(
        d.iter()
            .enumerate()
            .filter(|(_, &c)| c == b'\n')
            .map(|(i, _)| i + 1),
    );
    v.retain(|&i| i < d.len());
    if v.is_empty() {
        v.push(0);
    }
    v
}

/// What a target parses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `mesh::load` of file 0 (with file 1 as the PLOT3D solution when given).
    Mesh { solution: bool },
    /// A scene file (file 0) naming a valid mesh (file 1).
    Scene,
    /// A ParaView colour-map JSON.
    Tf,
    /// An image of linear values (`.npy` or `.exr`, by its name).
    Image,
    /// `render`'s flags (file 0, one a line), parsed as the command line parses them.
    Flags,
}

/// A fuzzing target: its seed files and which one is mutated.
pub struct Target {
    pub name: &'static str,
    pub kind: Kind,
    /// (file name, seed bytes); `mutated` indexes the one a case changes.
    pub files: Vec<(&'static str, Vec<u8>)>,
    pub mutated: usize,
    /// How a case changes it: [`mutate`], or a generator aimed at one class of input.
    pub mutator: fn(&[u8], &mut Rng) -> Vec<u8>,
}

/// Values a hostile header or flag holds where a size or a coordinate should be.
const HUGE: &[f64] = &[
    0.0,
    -1.0,
    1.0,
    2.0,
    16383.0,
    16384.0,
    16385.0,
    20000.0,
    65535.0,
    1e6,
    1e9,
    2147483647.0,
    4294967296.0,
    -2147483648.0,
    1e30,
    1e38,
    -1e308,
    1e308,
    1e-300,
    -0.5,
];

/// An OpenEXR seed with one header field set to a hostile value: a window corner,
/// the compression, or a byte of the attribute sizes, and then perhaps one more
/// generic mutation.
pub fn mutate_exr_header(data: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = data.to_vec();
    let field = |b: &[u8], key: &[u8]| {
        b.windows(key.len())
            .position(|w| w == key)
            .map(|i| i + key.len() + 4)
    };
    let keys: [&[u8]; 3] = [
        b"dataWindow\0box2i\0",
        b"displayWindow\0box2i\0",
        b"compression\0compression\0",
    ];
    for _ in 0..1 + rng.below(3) {
        let k = rng.below(keys.len());
        let Some(at) = field(&b, keys[k]) else {
            continue;
        };
        if k == 2 {
            b[at] = rng.below(12) as u8;
        } else {
            let v = HUGE[rng.below(HUGE.len())].clamp(i32::MIN as f64, i32::MAX as f64) as i32;
            let slot = at + 4 * rng.below(4);
            b[slot..slot + 4].copy_from_slice(&v.to_le_bytes());
        }
    }
    if rng.below(3) == 0 {
        b = mutate(&b, rng);
    }
    b
}

/// An `.npy` whose header claims a shape of hostile sides (0, 16385, 10⁹, 2⁶⁴−1 …)
/// over the seed's few bytes of data.
pub fn mutate_npy_shape(data: &[u8], rng: &mut Rng) -> Vec<u8> {
    let sides = [
        "0",
        "1",
        "4",
        "5",
        "16384",
        "16385",
        "1000000000",
        "4294967296",
        "18446744073709551615",
    ];
    let dims = 1 + rng.below(4);
    let shape: Vec<&str> = (0..dims).map(|_| sides[rng.below(sides.len())]).collect();
    let header = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({},), }}",
        shape.join(", ")
    );
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend(((header.len() + 1) as u16).to_le_bytes());
    b.extend(header.as_bytes());
    b.push(b'\n');
    // The seed's pixels, whatever the shape says.
    let body = data.len().saturating_sub(128).min(data.len());
    b.extend(&data[data.len() - body..]);
    b
}

/// A ParaView colour map of a hostile size (0 to 100,000 points), its positions
/// sometimes out of order, its opacities sometimes negative or huge.
pub fn mutate_tf_size(_: &[u8], rng: &mut Rng) -> Vec<u8> {
    let n = [0, 1, 2, 3, 17, 1000, 100_000][rng.below(7)];
    let shuffled = rng.below(4) == 0;
    let wild = rng.below(4) == 0;
    let mut rgb = Vec::with_capacity(4 * n);
    let mut opacity = Vec::with_capacity(4 * n);
    for i in 0..n {
        let x = if shuffled {
            rng.below(n) as f64
        } else {
            i as f64
        } / n.max(1) as f64;
        rgb.extend([x, (i % 7) as f64 / 6.0, 0.5, 0.25]);
        let a = if wild && rng.below(50) == 0 {
            HUGE[rng.below(HUGE.len())]
        } else {
            (i % 3) as f64 / 2.0
        };
        opacity.extend([x, a, 0.5, 0.0]);
    }
    serde_json::json!([{"Name": "n", "RGBPoints": rgb, "Points": opacity}])
        .to_string()
        .into_bytes()
}

/// A TOML row of numbers, `len` long or of any length up to 7, some huge.
fn hostile_row(rng: &mut Rng, len: usize) -> String {
    let n = if rng.below(2) == 0 { len } else { rng.below(8) };
    let v: Vec<String> = (0..n)
        .map(|_| {
            if rng.below(3) == 0 {
                format!("{:e}", HUGE[rng.below(HUGE.len())])
            } else {
                format!("{}", rng.below(3))
            }
        })
        .collect();
    format!("[{}]", v.join(", "))
}

/// A scene file (naming the seed mesh) with one array key given a hostile shape:
/// rows too short or too long, empty, or holding huge and negative values.
pub fn mutate_scene_shape(data: &[u8], rng: &mut Rng) -> Vec<u8> {
    let keys = [
        ("eye", 3, false),
        ("target", 3, false),
        ("up", 3, false),
        ("view", 2, false),
        ("tf_range", 2, false),
        ("clip", 4, true),
        ("isovalues", 4, true),
        ("lights", 6, true),
        ("tf", 5, true),
    ];
    let mut text = String::from_utf8_lossy(data).into_owned();
    for _ in 0..1 + rng.below(2) {
        let (key, len, rows) = keys[rng.below(keys.len())];
        let value = if rows {
            let r: Vec<String> = (0..rng.below(4)).map(|_| hostile_row(rng, len)).collect();
            format!("[{}]", r.join(", "))
        } else {
            hostile_row(rng, len)
        };
        // The key replaced where the seed has it, else added.
        let mut lines: Vec<String> = text
            .lines()
            .filter(|l| !l.starts_with(&format!("{key} ")) && !l.starts_with(&format!("{key}=")))
            .map(str::to_string)
            .collect();
        lines.push(format!("{key} = {value}"));
        text = lines.join("\n") + "\n";
    }
    text.into_bytes()
}

/// Command-line flags of `render`, one a line, numeric ones given negative and huge
/// values (a leading minus included).
pub fn mutate_flags(_: &[u8], rng: &mut Rng) -> Vec<u8> {
    let flags = [
        ("--eye", 3),
        ("--target", 3),
        ("--up", 3),
        ("--view", 2),
        ("--tf-range", 2),
        ("--clip", 4),
        ("--light", 3),
        ("--density", 1),
        ("--ortho-height", 1),
        ("--fov", 1),
        ("--big-value", 1),
        ("--iso-thicken", 1),
        ("--depth-cue", 1),
        ("--tolerance", 1),
    ];
    let mut args = vec![
        "--synthetic".to_string(),
        "sphere:3".into(),
        "--size".into(),
        "6x6".into(),
        "--path".into(),
        "reference".into(),
    ];
    for _ in 0..1 + rng.below(3) {
        let (flag, n) = flags[rng.below(flags.len())];
        let v: Vec<String> = (0..n)
            .map(|_| match rng.below(3) {
                0 => format!("{:e}", HUGE[rng.below(HUGE.len())]),
                1 => format!("-{}", rng.below(5)),
                _ => format!("{}", rng.below(4)),
            })
            .collect();
        args.push(flag.into());
        args.push(v.join(","));
    }
    if rng.below(3) == 0 {
        args.extend([
            "--model".into(),
            "iso".into(),
            "--iso".into(),
            format!("-{}:1,1,1", rng.below(2)),
        ]);
    }
    (args.join("\n") + "\n").into_bytes()
}

/// A 32-bit float OpenEXR image as `--raw FILE.exr` writes it.
fn exr_image(w: usize, h: usize) -> Vec<u8> {
    let p = std::env::temp_dir().join(format!("cellproj-seed-{}.exr", std::process::id()));
    let mut img = cellproj::image::Image::new(w, h, [0.25, 0.5, 0.75, 1.0]);
    img.data[0] = [2.0, -1.0, 1e-3, 0.5];
    img.write_exr(&p).expect("write the EXR seed");
    let b = std::fs::read(&p).expect("read the EXR seed");
    let _ = std::fs::remove_file(&p);
    b
}

/// Every reader and parser, with seeds in each encoding.
pub fn targets() -> Vec<Target> {
    let (pts, tets) = cube_tets();
    let vtk = ascii_vtk_tets(&pts, &tets, &lin(&pts)).into_bytes();
    let (grid, q) = plot3d_files(true, false, 0);
    let (grid_raw, q_raw) = plot3d_files(false, true, 0);
    let (node, ele) = tetgen_files();
    let mesh = |name, files: Vec<(&'static str, Vec<u8>)>, mutated, solution| Target {
        name,
        kind: Kind::Mesh { solution },
        files,
        mutated,
        mutator: mutate,
    };
    let mut v = vec![
        mesh("vtk-ascii", vec![("m.vtk", vtk.clone())], 0, false),
        mesh(
            "vtk-binary",
            vec![("m.vtk", binary_vtk_hexes(false))],
            0,
            false,
        ),
        mesh(
            "vtk-binary-5.1",
            vec![("m.vtk", binary_vtk_hexes(true))],
            0,
            false,
        ),
    ];
    for (name, format, compressed, u64h) in [
        ("vtu-ascii", "ascii", false, false),
        ("vtu-binary", "binary", false, false),
        ("vtu-binary-zlib", "binary", true, true),
        ("vtu-appended-raw", "appended_raw", false, false),
        ("vtu-appended-raw-zlib", "appended_raw", true, false),
        ("vtu-appended-base64", "appended_b64", false, true),
    ] {
        v.push(mesh(
            name,
            vec![("m.vtu", vtu(format, compressed, u64h))],
            0,
            false,
        ));
    }
    v.extend([
        mesh(
            "plot3d-grid",
            vec![("g.xyz", grid.clone()), ("g.q", q.clone())],
            0,
            true,
        ),
        mesh(
            "plot3d-solution",
            vec![("g.xyz", grid), ("g.q", q)],
            1,
            true,
        ),
        mesh(
            "plot3d-raw-le",
            vec![("g.xyz", grid_raw), ("g.q", q_raw)],
            0,
            true,
        ),
        mesh("gmsh-ascii", vec![("m.msh", gmsh(false))], 0, false),
        mesh("gmsh-binary", vec![("m.msh", gmsh(true))], 0, false),
        mesh(
            "tetgen-node",
            vec![
                ("c.node", node.clone().into_bytes()),
                ("c.ele", ele.clone().into_bytes()),
            ],
            0,
            false,
        ),
        mesh(
            "tetgen-ele",
            vec![("c.ele", ele.into_bytes()), ("c.node", node.into_bytes())],
            0,
            false,
        ),
        Target {
            name: "scene",
            kind: Kind::Scene,
            files: vec![
                ("s.toml", scene_toml("m.vtk").into_bytes()),
                ("m.vtk", vtk.clone()),
            ],
            mutated: 0,
            mutator: mutate,
        },
        Target {
            name: "tf-paraview",
            kind: Kind::Tf,
            files: vec![("tf.json", paraview_tf().into_bytes())],
            mutated: 0,
            mutator: mutate,
        },
        Target {
            name: "npy",
            kind: Kind::Image,
            files: vec![("a.npy", npy_image(5, 4))],
            mutated: 0,
            mutator: mutate,
        },
        Target {
            name: "exr",
            kind: Kind::Image,
            files: vec![("a.exr", exr_image(5, 4))],
            mutated: 0,
            mutator: mutate,
        },
        Target {
            name: "exr-header",
            kind: Kind::Image,
            files: vec![("a.exr", exr_image(5, 4))],
            mutated: 0,
            mutator: mutate_exr_header,
        },
        Target {
            name: "npy-shape",
            kind: Kind::Image,
            files: vec![("a.npy", npy_image(5, 4))],
            mutated: 0,
            mutator: mutate_npy_shape,
        },
        Target {
            name: "tf-size",
            kind: Kind::Tf,
            files: vec![("tf.json", paraview_tf().into_bytes())],
            mutated: 0,
            mutator: mutate_tf_size,
        },
        Target {
            name: "scene-shape",
            kind: Kind::Scene,
            files: vec![
                ("s.toml", scene_toml("m.vtk").into_bytes()),
                ("m.vtk", vtk.clone()),
            ],
            mutated: 0,
            mutator: mutate_scene_shape,
        },
        Target {
            name: "flags",
            kind: Kind::Flags,
            files: vec![("args", Vec::new())],
            mutated: 0,
            mutator: mutate_flags,
        },
    ]);
    v
}

/// What a run of one target found.
#[derive(Debug, Clone, Default)]
pub struct Stats {
    pub target: String,
    pub cases: usize,
    pub accepted: usize,
    pub rejected: usize,
    /// Each failure: what broke, and the file holding the input.
    pub failures: Vec<String>,
    pub max_ms: f64,
    /// Largest peak allocation of a case, bytes, and its ratio to the input size.
    pub peak_bytes: usize,
    pub peak_ratio: f64,
}

impl Stats {
    /// The report's row: target, cases, accepted, rejected, failures, slowest
    /// case (ms), peak allocation (MB) and its ratio to the input.
    pub fn row(&self) -> String {
        format!(
            "| {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.0} |",
            self.target,
            self.cases,
            self.accepted,
            self.rejected,
            self.failures.len(),
            self.max_ms,
            self.peak_bytes as f64 / 1e6,
            self.peak_ratio
        )
    }
}

/// The header of [`Stats::row`].
pub const REPORT_HEADER: &str = "| target | cases | accepted | rejected | failures | slowest ms | peak MB | peak / input |\n|---|---|---|---|---|---|---|---|";

/// A case may allocate this multiple of its input, plus a fixed allowance.
pub const MEMORY_FACTOR: usize = 256;
pub const MEMORY_SLACK: usize = 64 << 20;
/// A case running longer than this is a hang.
pub const HANG: Duration = Duration::from_secs(20);

/// Runs `cases` mutations of `t` (or until `budget` is spent) in `dir`.
pub fn fuzz(t: &Target, cases: usize, seed: u64, budget: Option<Duration>, dir: &Path) -> Stats {
    let start = Instant::now();
    let mut rng = Rng::new(
        seed ^ t
            .name
            .bytes()
            .fold(0u64, |h, b| h.wrapping_mul(31) ^ b as u64),
    );
    let mut st = Stats {
        target: t.name.to_string(),
        ..Default::default()
    };
    // The watchdog: a case past HANG ends the process with the case's name.
    let busy = Arc::new(AtomicU64::new(0));
    let done = Arc::new(AtomicBool::new(false));
    let name = t.name.to_string();
    // One clock for the cases and the watchdog.
    let t0 = Instant::now();
    let watch = {
        let (busy, done) = (busy.clone(), done.clone());
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(200));
                let since = busy.load(Ordering::Relaxed);
                let now = t0.elapsed().as_millis() as u64;
                if since > 0 && now.saturating_sub(since) > HANG.as_millis() as u64 {
                    eprintln!("fuzz: HANG in target {name}: a case ran past {HANG:?}; its input is in fuzz-case-{name}");
                    std::process::exit(3);
                }
            }
        })
    };
    for case in 0..cases {
        if budget.is_some_and(|b| start.elapsed() > b) {
            break;
        }
        let input = (t.mutator)(&t.files[t.mutated].1, &mut rng);
        let paths: Vec<PathBuf> = t
            .files
            .iter()
            .enumerate()
            .map(|(i, (n, seed))| {
                let p = dir.join(n);
                std::fs::write(&p, if i == t.mutated { &input } else { seed }).expect("write case");
                p
            })
            .collect();
        let _ = std::fs::write(dir.join(format!("fuzz-case-{}", t.name)), &input);
        busy.store(t0.elapsed().as_millis().max(1) as u64, Ordering::Relaxed);
        let c0 = Instant::now();
        let (outcome, peak) =
            measure(|| std::panic::catch_unwind(AssertUnwindSafe(|| run_case(t.kind, &paths))));
        let ms = c0.elapsed().as_secs_f64() * 1e3;
        busy.store(0, Ordering::Relaxed);
        st.cases += 1;
        st.max_ms = st.max_ms.max(ms);
        let ratio = peak as f64 / input.len().max(1) as f64;
        if peak > st.peak_bytes {
            st.peak_bytes = peak;
        }
        st.peak_ratio = st.peak_ratio.max(ratio);
        let mut fail = |what: String| {
            let keep = dir.join(format!("failure-{}-{case}", t.name));
            let _ = std::fs::write(&keep, &input);
            st.failures
                .push(format!("case {case}: {what} (input: {})", keep.display()));
        };
        if peak > MEMORY_FACTOR * input.len() + MEMORY_SLACK {
            fail(format!(
                "allocated {peak} bytes for {} bytes of input",
                input.len()
            ));
        }
        match outcome {
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                fail(format!("panic: {msg}"));
            }
            Ok(Ok(())) => st.accepted += 1,
            Ok(Err(Bad(msg))) => fail(msg),
            Ok(Err(Refused)) => st.rejected += 1,
        }
        if st.failures.len() >= 20 {
            break;
        }
    }
    done.store(true, Ordering::Relaxed);
    let _ = watch.join();
    st
}

/// How a case ended when it did not pass.
enum CaseError {
    /// Refused with a clear error (exit 2, naming the file).
    Refused,
    /// A contract break.
    Bad(String),
}
use CaseError::{Bad, Refused};

/// An error must be bad input (exit 2) and name one of the case's files.
fn refused(e: cellproj::Error, files: &[PathBuf]) -> CaseError {
    let msg = e.to_string();
    if e.exit_code() != 2 {
        return Bad(format!("exit {} for bad input: {msg}", e.exit_code()));
    }
    // A scene file may name a synthetic mesh, or another file of the case's
    // folder: its errors name that.
    let folder = files[0].parent().and_then(|p| p.to_str()).unwrap_or("\0");
    let named = msg.starts_with("synthetic ")
        || msg.contains(folder)
        || files.iter().any(|f| {
            f.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| msg.contains(n))
        });
    if !named {
        return Bad(format!("the error names no file: {msg}"));
    }
    Refused
}

fn finite_image(img: &cellproj::image::Image, what: &str) -> Result<(), CaseError> {
    match img.data.iter().flatten().find(|v| !v.is_finite()) {
        Some(v) => Err(Bad(format!("{what}: a non-finite pixel value {v}"))),
        None => Ok(()),
    }
}

/// Renders an accepted mesh or scene on the reference path, tiny.
fn render_reference(mut scene: cellproj::scene::Scene, files: &[PathBuf]) -> Result<(), CaseError> {
    scene.path = &cellproj::paths::REFERENCE;
    (scene.width, scene.height) = (scene.width.min(6), scene.height.min(6));
    // As `cellproj render` reports it: an error about a scene file's setting names the file.
    match cellproj::render::render(&scene) {
        Ok(out) => finite_image(&out.image, "reference image"),
        Err(e) => Err(refused(scene.attribute(e), files)),
    }
}

fn run_case(kind: Kind, files: &[PathBuf]) -> Result<(), CaseError> {
    use cellproj::scene::{Scene, SceneSettings};
    match kind {
        Kind::Mesh { solution } => {
            let opts = cellproj::mesh::LoadOptions {
                format: None,
                solution: solution.then(|| files[1].clone()),
            };
            let m = cellproj::mesh::load(&files[0], &opts).map_err(|e| refused(e, files))?;
            if m.points.iter().any(|p| !p.is_finite()) {
                return Err(Bad("an accepted mesh has a non-finite point".into()));
            }
            if m.tets
                .iter()
                .flatten()
                .any(|&i| i as usize >= m.points.len())
            {
                return Err(Bad("an accepted mesh has an index out of range".into()));
            }
            let scene = Scene::resolve(SceneSettings {
                mesh: Some(files[0].clone()),
                solution: opts.solution.clone(),
                model: Some("emission".into()),
                ..Default::default()
            })
            .map_err(|e| Bad(format!("a default scene did not resolve: {e}")))?;
            render_reference(scene, files)
        }
        Kind::Scene => {
            let scene = Scene::from_file_and_flags(Some(&files[0]), SceneSettings::default())
                .map_err(|e| refused(e, files))?;
            // A synthetic scene is the generator's work, not the file's: small ones only.
            if let cellproj::scene::MeshSource::Synthetic(name) = &scene.source {
                let n: usize = name
                    .rsplit(':')
                    .next()
                    .and_then(|n| n.parse().ok())
                    .unwrap_or(0);
                if n > 12 || !name.contains(':') {
                    return Ok(());
                }
            }
            render_reference(scene, files)
        }
        Kind::Tf => {
            let spec = files[0].to_str().unwrap_or_default();
            let (tf, _) = cellproj::optics::tf::TransferFunction::parse_spec(spec)
                .map_err(|e| refused(e, files))?;
            let t = cellproj::optics::tables::Table::build(
                cellproj::optics::Model::Emission,
                &tf,
                1.0,
                [0.0, 1.0],
                1.0,
                8,
                f64::MAX,
                0.0,
            );
            match t {
                Some(t) if t.values.iter().any(|v| !v.is_finite()) => {
                    Err(Bad("an accepted TF gives a non-finite table".into()))
                }
                _ => Ok(()),
            }
        }
        Kind::Flags => {
            use clap::{Args, FromArgMatches};
            let text = std::fs::read_to_string(&files[0]).unwrap_or_default();
            let cmd =
                SceneSettings::augment_args(clap::Command::new("render").no_binary_name(true));
            // clap's own refusal (a malformed number) is exit 2 with the flag named.
            let Ok(m) = cmd.try_get_matches_from(text.lines()) else {
                return Err(Refused);
            };
            let settings = SceneSettings::from_arg_matches(&m).map_err(|_| Refused)?;
            // The flags' errors name a flag, not a file: exit 2 is what is asked.
            let usage = |e: cellproj::Error| match e.exit_code() {
                2 => Refused,
                code => Bad(format!("exit {code} for bad flags: {e}")),
            };
            let scene = Scene::resolve(settings).map_err(usage)?;
            match cellproj::render::render(&scene) {
                Ok(out) => finite_image(&out.image, "reference image"),
                Err(e) => Err(usage(e)),
            }
        }
        Kind::Image => {
            let img = cellproj::image::Image::read_raw(&files[0]).map_err(|e| refused(e, files))?;
            if img.data.len() != img.width * img.height {
                return Err(Bad("an accepted image's pixels do not fill it".into()));
            }
            Ok(())
        }
    }
}
