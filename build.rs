//! Links the system's shaderc where it is installed, and says which shaderc the build got.
//!
//! The `shaderc` crate (with `prefer-static-linking`, no `build-from-source`) looks for a
//! native library in `SHADERC_LIB_DIR`, `$VULKAN_SDK/lib`, pkg-config's `shaderc` (which
//! .cargo/config.toml turns off), then the multiarch directory (`/usr/lib/x86_64-linux-gnu` on Debian), and builds shaderc
//! from its C++ source (cmake, ~9 minutes on 2 cores) only where none is found. This
//! script repeats that search so that it knows the outcome, and:
//!
//! - where a `libshaderc_combined.a` is found (Debian 12's `libshaderc-dev` 2023.2), adds
//!   what Debian's combined archive leaves out: glslang's and SPIRV-Tools' static
//!   libraries (`glslang-dev`, `spirv-tools`), given to the linker in one group since they
//!   refer to each other, then the C++ runtime;
//! - where only a shared `libshaderc.so` is found, stops with the packages to install:
//!   Debian's leaves glslang's symbols undefined, so that link would fail later with a
//!   page of undefined references;
//! - otherwise says that shaderc is being built from source, and how to skip that.
//!
//! `tools/setup.sh` installs the three packages.
use std::env;
use std::path::{Path, PathBuf};

/// glslang's and SPIRV-Tools' static libraries, as Debian 12 ships them, in the order a
/// one-pass linker would want them (the group makes the order matter less).
const COMPANIONS: &[&str] = &[
    "glslang",
    "MachineIndependent",
    "GenericCodeGen",
    "OSDependent",
    "OGLCompiler",
    "HLSL",
    "glslang-default-resource-limits",
    "SPIRV",
    "SPIRV-Tools-opt",
    "SPIRV-Tools",
];

const PACKAGES: &str = "libshaderc-dev glslang-dev spirv-tools";

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    for var in [
        "SHADERC_LIB_DIR",
        "VULKAN_SDK",
        "SHADERC_NO_PKG_CONFIG",
        "PKG_CONFIG_PATH",
    ] {
        println!("cargo:rerun-if-env-changed={var}");
    }
    let from_source = format!(
        "building it from source (about 9 minutes on 2 cores; `apt-get install {PACKAGES}` \
         or tools/setup.sh skips this)"
    );
    let dir = match search() {
        Search::Dir(dir) => dir,
        Search::PkgConfig(dir) => {
            println!(
                "cargo:warning=shaderc: linking the shared library that pkg-config names in {} \
                 (SHADERC_NO_PKG_CONFIG is unset; Debian's is incomplete, see .cargo/config.toml)",
                dir.display()
            );
            return;
        }
        Search::Nothing => {
            println!("cargo:warning=shaderc: no system library directory; {from_source}; it needs cmake, python3 and g++");
            return;
        }
    };
    let combined = dir.join("libshaderc_combined.a");
    println!("cargo:rerun-if-changed={}", combined.display());
    if combined.exists() {
        link_system_combined(&dir);
    } else if dir.join("libshaderc.so").exists() || dir.join("libshaderc_shared.so").exists() {
        panic!(
            "shaderc: {} has a shared libshaderc but no libshaderc_combined.a; Debian's shared \
             library leaves glslang's symbols undefined. Install {PACKAGES} (tools/setup.sh), \
             or set SHADERC_LIB_DIR to a directory holding a complete shaderc",
            dir.display()
        );
    } else {
        println!(
            "cargo:warning=shaderc: no library in {}; {from_source}",
            dir.display()
        );
    }
}

/// Debian's combined archive holds shaderc alone: glslang and SPIRV-Tools come from their
/// own packages' static libraries, linked after it in one group.
fn link_system_combined(dir: &Path) {
    let missing: Vec<&str> = COMPANIONS
        .iter()
        .copied()
        .filter(|lib| !dir.join(format!("lib{lib}.a")).exists())
        .collect();
    if !missing.is_empty() {
        panic!(
            "shaderc: {} has libshaderc_combined.a but not the static libraries it needs: {}. \
             Install {PACKAGES} (tools/setup.sh)",
            dir.display(),
            missing
                .iter()
                .map(|l| format!("lib{l}.a"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    // The shaderc crate bundles libshaderc_combined.a into its rlib; link arguments come
    // after every rlib on the command line, so the group resolves what shaderc leaves open.
    println!("cargo:rustc-link-arg=-L{}", dir.display());
    println!("cargo:rustc-link-arg=-Wl,--start-group");
    for lib in COMPANIONS {
        println!("cargo:rustc-link-arg=-l{lib}");
    }
    println!("cargo:rustc-link-arg=-Wl,--end-group");
    println!("cargo:rustc-link-arg=-lstdc++");
    println!(
        "cargo:warning=shaderc: linking the system library {} with glslang and SPIRV-Tools from {}",
        dir.join("libshaderc_combined.a").display(),
        dir.display()
    );
}

/// Where the `shaderc` crate will look.
enum Search {
    /// A directory whose static or shared library it links, or, holding neither, builds
    /// from source.
    Dir(PathBuf),
    /// pkg-config's answer: the crate links the shared library it names.
    PkgConfig(PathBuf),
    /// Nowhere: it builds from source.
    Nothing,
}

/// The `shaderc` crate's search, in its order (shaderc-sys 0.10's build script):
/// `SHADERC_LIB_DIR`, `$VULKAN_SDK/lib`, pkg-config unless `SHADERC_NO_PKG_CONFIG` is
/// set, the multiarch directory.
fn search() -> Search {
    if let Some(dir) = env::var_os("SHADERC_LIB_DIR") {
        return PathBuf::from(dir)
            .canonicalize()
            .map_or(Search::Nothing, Search::Dir);
    }
    if let Some(sdk) = env::var_os("VULKAN_SDK") {
        return Search::Dir(PathBuf::from(sdk).join("lib"));
    }
    if env::var_os("SHADERC_NO_PKG_CONFIG").is_none() {
        if let Some(dir) = pkg_config_libdir() {
            return Search::PkgConfig(dir);
        }
    }
    if env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("linux") {
        return Search::Nothing;
    }
    let arch = match env::var("CARGO_CFG_TARGET_ARCH")
        .unwrap_or_default()
        .as_str()
    {
        "x86" => "i386".to_string(),
        arch => arch.to_string(),
    };
    let multiarch = PathBuf::from(format!("/usr/lib/{arch}-linux-gnu"));
    Search::Dir(if multiarch.is_dir() {
        multiarch
    } else if arch == "x86_64" && Path::new("/usr/lib64").is_dir() {
        PathBuf::from("/usr/lib64")
    } else {
        PathBuf::from("/usr/lib")
    })
}

/// pkg-config's first `-L` directory for `shaderc`, as the crate reads it.
fn pkg_config_libdir() -> Option<PathBuf> {
    let out = std::process::Command::new("pkg-config")
        .args(["--libs-only-L", "shaderc"])
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    String::from_utf8(out.stdout)
        .ok()?
        .split_whitespace()
        .find_map(|flag| flag.strip_prefix("-L"))
        .map(PathBuf::from)
}
