//! The packaging step: `cargo run --release -p packaging [-- --only <identifier>] [--host-glibc]`,
//! and the merge of FMUs packaged on several hosts:
//! `cargo run --release -p packaging -- merge <out.fmu> <a.fmu> <b.fmu> ...`.
//!
//! Packaging builds the shared library for the host's FMI platform (`packaging::platform`:
//! `linux64`/`.so`, `win64`/`.dll`, `darwin64`/`.dylib`) with the stripped `fmu-release` profile;
//! on Linux with `cargo zigbuild` for the glibc baseline `GLIBC_BASELINE`, found on `PATH` or in
//! the workspace's `venv/bin` (where `tests/run` and `packaging/demo` install it with the
//! `ziglang` package; `--host-glibc` builds with plain cargo instead, for the build host's glibc).
//! Then it writes, for every model of the table (or only the one named by `--only`),
//! `target/fmu/<identifier>.fmu` (`packaging::fmu`): `modelDescription.xml`, rendered from the
//! table; and the FMI 3.0 archive of the same model, `target/fmu3/<identifier>.fmu`, with the
//! FMI 3.0 model description of the same table, the same library (it exports both the `fmi2*`
//! and the `fmi3*` functions) in `binaries/x86_64-linux/` (FMI 3.0's platform folders), and the
//! same documentation with a paragraph on what FMI 3.0 changes; in each: `binaries/<platform>/<identifier>.<suffix>`, the library (one serves every model; the
//! GUID or the instantiation token tells it which); `documentation/index.html` (the templates in `packaging/templates/`,
//! compiled into this binary) and the licence.
//!
//! `merge` writes one `.fmu` with the binaries of all the given ones, which must be packagings of
//! the same sources (same model description, same documentation): run the packaging on each
//! host, bring the `.fmu` files together and merge them, so that one archive runs everywhere.
//!
//! The target directory is `$CARGO_TARGET_DIR` if set, else `target/` in the workspace root (the
//! parent of this crate's manifest directory). Entries carry a fixed time stamp, so that packaging
//! the same inputs twice gives the same bytes. Every failure is a message on stderr and a
//! non-zero exit status.

use leadscrew_models::table::MODELS;
use leadscrew_models::ModelKind;
use packaging::fmu;
use packaging::model_description::{documentation_fmi3, render, render_documentation, render_fmi3};
use packaging::platform::{self, Platform, GLIBC_BASELINE, PROFILE};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

enum Args {
    Package {
        only: Option<String>,
        host_glibc: bool,
    },
    Merge {
        out: PathBuf,
        parts: Vec<PathBuf>,
    },
}

fn usage() -> String {
    let ids: Vec<&str> = MODELS.iter().map(|m| m.identifier).collect();
    format!(
        "usage: cargo run --release -p packaging [-- --only <identifier>] [--host-glibc]\n\
         \x20      builds the library and writes target/fmu/<identifier>.fmu for every model\n\
         \x20      (--host-glibc: for the build host's glibc, without cargo-zigbuild)\n\
         usage: cargo run --release -p packaging -- merge <out.fmu> <a.fmu> <b.fmu> ...\n\
         \x20      one .fmu with the binaries of every given one (the same FMU packaged on several hosts)\n\
         identifiers: {}",
        ids.join(", ")
    )
}

fn parse_args() -> Result<Option<Args>, String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("merge") {
        let mut paths: Vec<PathBuf> = args[1..].iter().map(PathBuf::from).collect();
        if paths.len() < 2 {
            return Err(format!(
                "merge needs the output and at least one .fmu\n{}",
                usage()
            ));
        }
        let out = paths.remove(0);
        return Ok(Some(Args::Merge { out, parts: paths }));
    }
    let mut only = None;
    let mut host_glibc = false;
    let mut it = args.into_iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "-h" | "--help" => return Ok(None),
            "--host-glibc" => host_glibc = true,
            "--only" => {
                let id = it
                    .next()
                    .ok_or_else(|| format!("--only needs an identifier\n{}", usage()))?;
                if ModelKind::from_identifier(&id).is_none() {
                    return Err(format!("--only {id}: no such model\n{}", usage()));
                }
                only = Some(id);
            }
            _ => return Err(format!("unknown argument {a:?}\n{}", usage())),
        }
    }
    Ok(Some(Args::Package { only, host_glibc }))
}

/// The workspace root: the parent of this crate's manifest directory.
fn workspace_root() -> Result<PathBuf, String> {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .ok_or_else(|| format!("{} has no parent directory", env!("CARGO_MANIFEST_DIR")))
}

/// `$CARGO_TARGET_DIR` (made absolute against the current directory, as cargo reads it), else
/// `<root>/target`.
fn target_dir(root: &Path) -> Result<PathBuf, String> {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) if !d.is_empty() => {
            let d = PathBuf::from(d);
            if d.is_absolute() {
                Ok(d)
            } else {
                let cwd = std::env::current_dir()
                    .map_err(|e| format!("cannot read the current directory: {e}"))?;
                Ok(cwd.join(d))
            }
        }
        _ => Ok(root.join("target")),
    }
}

/// `cargo-zigbuild` on `PATH`, else in the workspace's venv; with the directory to put first on
/// `PATH` so that it finds zig (`python3 -m ziglang` of the same venv).
fn find_zigbuild(root: &Path) -> Option<(PathBuf, Option<PathBuf>)> {
    let venv_bin = root.join("venv").join("bin");
    let in_venv = venv_bin.join("cargo-zigbuild");
    if in_venv.is_file() {
        return Some((in_venv, Some(venv_bin)));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("cargo-zigbuild"))
        .find(|p| p.is_file())
        .map(|p| (p, None))
}

/// Builds the library for `host` and returns the path of the file cargo wrote.
fn build_library(
    root: &Path,
    target: &Path,
    host: &Platform,
    host_glibc: bool,
) -> Result<PathBuf, String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut args: Vec<String> = Vec::new();
    let mut cmd = match (host.folder, host_glibc) {
        ("linux64", false) => {
            let (zigbuild, bin) = find_zigbuild(root).ok_or_else(|| {
                format!(
                    "cargo-zigbuild not found (on PATH or in {}): it builds the library for glibc \
                     {GLIBC_BASELINE}, so that the FMUs load on older Linux distributions. Install it with \
                     `bash tests/run` or `python3 -m venv venv && venv/bin/pip install -r packaging/requirements.txt`, \
                     or pass --host-glibc to package for this machine's glibc only",
                    root.join("venv/bin").display()
                )
            })?;
            let mut c = Command::new(&zigbuild);
            if let Some(bin) = bin {
                let path = std::env::var_os("PATH").unwrap_or_default();
                let joined =
                    std::env::join_paths(std::iter::once(bin).chain(std::env::split_paths(&path)))
                        .map_err(|e| format!("cannot extend PATH: {e}"))?;
                c.env("PATH", joined);
            }
            args.push(zigbuild.display().to_string());
            args.push("zigbuild".into());
            c.arg("zigbuild");
            c
        }
        _ => {
            args.push(Path::new(&cargo).display().to_string());
            args.push("build".into());
            let mut c = Command::new(&cargo);
            c.arg("build");
            c
        }
    };
    let mut rest: Vec<String> = ["--profile", PROFILE, "--lib", "-p", "leadscrew-fmu"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    if let Some(t) = host.triple {
        rest.push("--target".into());
        rest.push(if host.folder == "linux64" && !host_glibc {
            format!("{t}.{GLIBC_BASELINE}")
        } else {
            t.to_string()
        });
    }
    args.extend(rest.iter().cloned());
    let shown = args.join(" ");
    eprintln!("running {shown}");
    let status = cmd
        .args(&rest)
        .current_dir(root)
        .env("CARGO_TARGET_DIR", target)
        .env("CARGO", &cargo)
        .status()
        .map_err(|e| format!("cannot run {shown}: {e}"))?;
    if status.success() {
        Ok(platform::library_path(target, host))
    } else {
        Err(format!("{shown} failed ({status})"))
    }
}

fn package(only: Option<&str>, host_glibc: bool) -> Result<(), String> {
    let host = platform::host().ok_or_else(|| {
        format!(
            "this host is no FMI 2.0 platform the packaging knows ({})",
            platform::PLATFORMS
                .iter()
                .map(|p| p.folder)
                .collect::<Vec<_>>()
                .join(", ")
        )
    })?;
    let root = workspace_root()?;
    let target = target_dir(&root)?;
    let lib_path = build_library(&root, &target, &host, host_glibc)?;
    let library = std::fs::read(&lib_path).map_err(|e| {
        format!(
            "cannot read the shared library {}: {e} (did the build put it elsewhere?)",
            lib_path.display()
        )
    })?;

    let out = target.join("fmu");
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let out3 = target.join("fmu3");
    std::fs::create_dir_all(&out3).map_err(|e| format!("cannot create {}: {e}", out3.display()))?;
    for m in MODELS {
        if only.is_some_and(|id| id != m.identifier) {
            continue;
        }
        let path = out.join(format!("{}.fmu", m.identifier));
        let html = render_documentation(m.kind)?;
        let entries = fmu::entries(m.identifier, &render(m.kind), &html, &host, &library);
        fmu::write(&path, &entries)?;
        let size = std::fs::metadata(&path).map(|md| md.len()).unwrap_or(0);
        println!(
            "wrote {} ({size} bytes, {} {}, {})",
            path.display(),
            m.identifier,
            m.guid,
            host.entry(m.identifier)
        );
        let path = out3.join(format!("{}.fmu", m.identifier));
        let html3 = documentation_fmi3(&html);
        let entries =
            fmu::entries_fmi3(m.identifier, &render_fmi3(m.kind), &html3, &host, &library);
        fmu::write(&path, &entries)?;
        let size = std::fs::metadata(&path).map(|md| md.len()).unwrap_or(0);
        println!(
            "wrote {} ({size} bytes, FMI 3.0, {} {}, {})",
            path.display(),
            m.identifier,
            m.token,
            host.entry_fmi3(m.identifier)
        );
    }
    Ok(())
}

fn merge(out: &Path, parts: &[PathBuf]) -> Result<(), String> {
    let mut read = Vec::new();
    for p in parts {
        read.push((p.display().to_string(), fmu::read(p)?));
    }
    let merged = fmu::merge(&read)?;
    fmu::write(out, &merged)?;
    let binaries: Vec<&str> = merged
        .keys()
        .filter(|k| k.starts_with("binaries/"))
        .map(String::as_str)
        .collect();
    println!("wrote {} ({})", out.display(), binaries.join(", "));
    Ok(())
}

fn main() -> ExitCode {
    match parse_args() {
        Ok(None) => {
            println!("{}", usage());
            ExitCode::SUCCESS
        }
        Ok(Some(args)) => match match &args {
            Args::Package { only, host_glibc } => package(only.as_deref(), *host_glibc),
            Args::Merge { out, parts } => merge(out, parts),
        } {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("packaging: error: {e}");
                ExitCode::FAILURE
            }
        },
        Err(e) => {
            eprintln!("packaging: error: {e}");
            ExitCode::from(2)
        }
    }
}
