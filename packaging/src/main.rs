//! The packaging step: `cargo run --release -p packaging [-- --only <identifier>]`.
//!
//! Builds the shared library (`$CARGO build --release --lib -p leadscrew-fmu`), then writes, for
//! every model of the table (or only the one named by `--only`), `target/fmu/<identifier>.fmu`:
//! a zip (deflate) holding
//!
//! - `modelDescription.xml`, rendered from the table by `packaging::model_description::render`;
//! - `binaries/linux64/<identifier>.so`, a copy of `target/release/libleadscrew_fmu.so` (one
//!   library serves every model; the GUID tells it which);
//! - `documentation/index.html`, from `render_documentation` (the templates in
//!   `packaging/templates/`, compiled into this binary).
//!
//! The target directory is `$CARGO_TARGET_DIR` if set, else `target/` in the workspace root (the
//! parent of this crate's manifest directory). Entries carry a fixed time stamp, so that packaging
//! the same inputs twice gives the same bytes. Every failure is a message on stderr and a
//! non-zero exit status.

use leadscrew_models::table::MODELS;
use leadscrew_models::ModelKind;
use packaging::model_description::{render, render_documentation};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

/// The FMI 2.0 platform folder of the host, the only platform this step packages.
const PLATFORM: &str = "linux64";

/// The shared library cargo builds for the `leadscrew-fmu` crate.
const LIBRARY: &str = "libleadscrew_fmu.so";

struct Args {
    only: Option<String>,
}

fn usage() -> String {
    let ids: Vec<&str> = MODELS.iter().map(|m| m.identifier).collect();
    format!(
        "usage: cargo run --release -p packaging [-- --only <identifier>]\n\
         builds the library and writes target/fmu/<identifier>.fmu for every model\n\
         identifiers: {}",
        ids.join(", ")
    )
}

fn parse_args() -> Result<Option<Args>, String> {
    let mut only = None;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "-h" | "--help" => return Ok(None),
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
    Ok(Some(Args { only }))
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

fn build_library(root: &Path, target: &Path) -> Result<(), String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let shown = Path::new(&cargo).display().to_string();
    eprintln!("running {shown} build --release --lib -p leadscrew-fmu");
    let status = Command::new(&cargo)
        .args(["build", "--release", "--lib", "-p", "leadscrew-fmu"])
        .current_dir(root)
        .env("CARGO_TARGET_DIR", target)
        .status()
        .map_err(|e| format!("cannot run {shown}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!(
            "{shown} build --release --lib -p leadscrew-fmu failed ({status})"
        ))
    }
}

fn write_fmu(
    path: &Path,
    identifier: &str,
    xml: &str,
    html: &str,
    library: &[u8],
) -> Result<(), String> {
    let tmp = path.with_extension("fmu.part");
    let file =
        std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default());
    let entries: [(String, &[u8], u32); 3] = [
        ("modelDescription.xml".to_string(), xml.as_bytes(), 0o644),
        (
            format!("binaries/{PLATFORM}/{identifier}.so"),
            library,
            0o755,
        ),
        (
            "documentation/index.html".to_string(),
            html.as_bytes(),
            0o644,
        ),
    ];
    let mut zip = ZipWriter::new(file);
    for (name, bytes, mode) in entries {
        zip.start_file(name.as_str(), options.unix_permissions(mode))
            .and_then(|()| zip.write_all(bytes).map_err(zip::result::ZipError::from))
            .map_err(|e| format!("cannot write {name} into {}: {e}", tmp.display()))?;
    }
    let file = zip
        .finish()
        .map_err(|e| format!("cannot finish {}: {e}", tmp.display()))?;
    file.sync_all()
        .map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    drop(file);
    std::fs::rename(&tmp, path)
        .map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))
}

fn run(args: &Args) -> Result<(), String> {
    if !(cfg!(target_os = "linux") && cfg!(target_arch = "x86_64")) {
        return Err(format!(
            "only the {PLATFORM} platform (Linux, x86_64) is supported"
        ));
    }
    let root = workspace_root()?;
    let target = target_dir(&root)?;
    build_library(&root, &target)?;

    let lib_path = target.join("release").join(LIBRARY);
    let library = std::fs::read(&lib_path).map_err(|e| {
        format!(
            "cannot read the shared library {}: {e} (did the build put it elsewhere?)",
            lib_path.display()
        )
    })?;

    let out = target.join("fmu");
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    for m in MODELS {
        if args.only.as_deref().is_some_and(|id| id != m.identifier) {
            continue;
        }
        let path = out.join(format!("{}.fmu", m.identifier));
        let html = render_documentation(m.kind)?;
        write_fmu(&path, m.identifier, &render(m.kind), &html, &library)?;
        let size = std::fs::metadata(&path).map(|md| md.len()).unwrap_or(0);
        println!(
            "wrote {} ({size} bytes, {} {})",
            path.display(),
            m.identifier,
            m.guid
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match parse_args() {
        Ok(None) => {
            println!("{}", usage());
            ExitCode::SUCCESS
        }
        Ok(Some(args)) => match run(&args) {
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
