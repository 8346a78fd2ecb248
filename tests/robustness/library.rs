//! The library the robustness tests load, and their instances of it (the C ABI itself, the
//! logger and `Inst` are `tests/common/ffi.rs`).
//!
//! Which library: `LEADSCREW_FMU_LIB` if set; else the `.so` inside the packaged
//! `target/fmu/LeadScrewBasic.fmu` (every FMU holds the same library), extracted once to
//! `target/robustness/`; run `cargo run --release -p packaging` first.

use std::io::Read as _;
use std::path::{Path, PathBuf};

use leadscrew_models::ModelKind;

use crate::ffi::{self, Api, Inst};

/// The loaded library (once per process).
pub fn api() -> &'static Api {
    ffi::api_once(|| Api::load(&library_path()))
}

/// The packaged library (see the module doc).
pub fn library_path() -> PathBuf {
    if let Some(p) = ffi::env_library() {
        return p;
    }
    let target = ffi::target_dir();
    let fmu = target.join("fmu").join("LeadScrewBasic.fmu");
    let out = target.join("robustness");
    match extract(&fmu, &out) {
        Ok(p) => p,
        Err(e) => {
            panic!("{e}: run `cargo run --release -p packaging` first, or set LEADSCREW_FMU_LIB")
        }
    }
}

/// Extracts `binaries/linux64/<id>.so` of `fmu` into `out` (unless it is there and as new).
fn extract(fmu: &Path, out: &Path) -> Result<PathBuf, String> {
    let file = std::fs::File::open(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let name = "binaries/linux64/LeadScrewBasic.so";
    let mut entry = zip
        .by_name(name)
        .map_err(|e| format!("{}: no {name}: {e}", fmu.display()))?;
    let mut bytes = Vec::new();
    entry
        .read_to_end(&mut bytes)
        .map_err(|e| format!("{}: {e}", fmu.display()))?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let path = out.join("LeadScrewBasic.so");
    if std::fs::read(&path).ok().as_deref() != Some(&bytes[..]) {
        // a unique name, then rename: other test processes may load it meanwhile
        let tmp = out.join(format!("LeadScrewBasic.so.{}", std::process::id()));
        std::fs::write(&tmp, &bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, &path).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(path)
}

/// The robustness tests' instances: of this library, with a (nonexistent) resource location.
impl Inst {
    pub fn new(kind: ModelKind) -> Inst {
        Inst::named(kind, "inst", false)
    }

    pub fn named(kind: ModelKind, name: &str, logging_on: bool) -> Inst {
        Inst::instantiate(
            api(),
            kind,
            name,
            logging_on,
            Some(c"file:///nonexistent/resources/"),
        )
    }
}
