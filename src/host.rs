//! The machine a figure was measured on (GUIDE §7 `host`).
//!
//! Under lavapipe the device *is* the processor: its rasterizer threads, its SIMD width
//! and its caches decide which stage of a path is the bottleneck, and the same Mesa on
//! another processor can reverse the order of two paths. Every report therefore names
//! the processor beside the device and driver. Read once per process from Linux's
//! `/proc` (other systems get what the standard library can tell).
use serde::Serialize;
use std::sync::OnceLock;

/// The SIMD features that matter to llvmpipe's code generation, as GUIDE §7 spells
/// them, each with its `/proc/cpuinfo` flag.
const ISA: &[(&str, &str)] = &[
    ("sse4_2", "sse4.2"),
    ("avx", "avx"),
    ("avx2", "avx2"),
    ("fma", "fma"),
    ("f16c", "f16c"),
    ("avx512f", "avx512f"),
    ("avx512bw", "avx512bw"),
    ("avx512vl", "avx512vl"),
    ("avx512dq", "avx512dq"),
    ("asimd", "neon"),
    ("sve", "sve"),
];

#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct Host {
    /// The processor's model name (`/proc/cpuinfo`'s `model name`).
    pub cpu: String,
    /// Vendor, family, model and stepping, which tell apart processors sold under one
    /// name (a virtual machine's "AMD EPYC" is Zen 2, 3 or 4 by its family and model).
    pub cpu_id: String,
    /// Logical processors this process may run on.
    pub cores: usize,
    /// The SIMD features present, among those in [`ISA`].
    pub isa: Vec<String>,
    pub memory_bytes: u64,
    /// The kernel's release.
    pub kernel: String,
}

impl Host {
    /// This machine, read once.
    pub fn this() -> &'static Host {
        static HOST: OnceLock<Host> = OnceLock::new();
        HOST.get_or_init(|| {
            Host::from_proc(
                &std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default(),
                &std::fs::read_to_string("/proc/meminfo").unwrap_or_default(),
                std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default(),
                std::thread::available_parallelism().map_or(0, |n| n.get()),
            )
        })
    }

    /// The host described by the text of `/proc/cpuinfo` and `/proc/meminfo`, the kernel
    /// release and the count of usable processors.
    pub fn from_proc(cpuinfo: &str, meminfo: &str, kernel: String, cores: usize) -> Host {
        // The first processor's block describes them all on the machines we measure.
        let first = cpuinfo.split("\n\n").next().unwrap_or("");
        let field = |name: &str| {
            first.lines().find_map(|l| {
                let (k, v) = l.split_once(':')?;
                (k.trim() == name).then(|| v.trim().to_string())
            })
        };
        let flags = field("flags")
            .or_else(|| field("Features"))
            .unwrap_or_default();
        let flags: Vec<&str> = flags.split_whitespace().collect();
        let isa = ISA
            .iter()
            .filter(|(flag, _)| flags.contains(flag))
            .map(|(_, name)| name.to_string())
            .collect();
        let cpu = field("model name")
            .or_else(|| field("Processor"))
            .unwrap_or_else(|| std::env::consts::ARCH.to_string());
        let id: Vec<String> = [
            ("vendor_id", ""),
            ("cpu family", "family "),
            ("model", "model "),
            ("stepping", "stepping "),
            ("CPU implementer", "implementer "),
            ("CPU part", "part "),
        ]
        .iter()
        .filter_map(|(k, label)| field(k).map(|v| format!("{label}{v}")))
        .collect();
        let memory_bytes = meminfo
            .lines()
            .find_map(|l| {
                let rest = l.strip_prefix("MemTotal:")?;
                let kb: u64 = rest.trim().trim_end_matches("kB").trim().parse().ok()?;
                kb.checked_mul(1024)
            })
            .unwrap_or(0);
        let kernel = match kernel.trim() {
            "" => std::env::consts::OS.to_string(),
            k => k.to_string(),
        };
        Host {
            cpu,
            cpu_id: id.join(" "),
            cores,
            isa,
            memory_bytes,
            kernel,
        }
    }

    /// One line for a table's machine header: processor, identity, cores, SIMD, memory,
    /// kernel.
    pub fn line(&self) -> String {
        let id = if self.cpu_id.is_empty() {
            String::new()
        } else {
            format!(" ({})", self.cpu_id)
        };
        format!(
            "{}{id}, {} cores, {}, {:.0} GiB, kernel {}",
            self.cpu,
            self.cores,
            if self.isa.is_empty() {
                "no SIMD flags read".to_string()
            } else {
                self.isa.join(" ")
            },
            self.memory_bytes as f64 / (1u64 << 30) as f64,
            self.kernel
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CPUINFO: &str =
        "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 25\nmodel\t\t: 1\n\
model name\t: AMD EPYC\nstepping\t: 1\nflags\t\t: fpu sse sse2 fma sse4_1 sse4_2 avx f16c avx2\n\n\
processor\t: 1\nvendor_id\t: AuthenticAMD\nflags\t\t: fpu avx512f\n";

    #[test]
    fn reads_the_first_processor() {
        let h = Host::from_proc(
            CPUINFO,
            "MemTotal:       24683536 kB\n",
            "6.1.0\n".into(),
            2,
        );
        assert_eq!(h.cpu, "AMD EPYC");
        assert_eq!(h.cpu_id, "AuthenticAMD family 25 model 1 stepping 1");
        assert_eq!(h.isa, ["sse4.2", "avx", "avx2", "fma", "f16c"]);
        assert_eq!(h.memory_bytes, 24683536 * 1024);
        assert_eq!(h.kernel, "6.1.0");
        assert_eq!(h.cores, 2);
        assert!(h.line().starts_with("AMD EPYC (AuthenticAMD family 25 model 1 stepping 1), 2 cores, sse4.2 avx avx2 fma f16c, 24 GiB"), "{}", h.line());
    }

    #[test]
    fn empty_proc_still_names_something() {
        let h = Host::from_proc("", "", String::new(), 1);
        assert!(!h.cpu.is_empty() && !h.kernel.is_empty());
        assert_eq!(h.memory_bytes, 0);
        assert!(h.line().contains("no SIMD flags read"));
    }
}
