//! Where things are: the workspace, cargo's target folder, the shared library this cargo
//! invocation built, and the packaged FMUs.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use leadscrew_models::ModelKind;

/// The environment variable that names a shared library to load instead of the one cargo built.
pub const LIB_ENV: &str = "LEADSCREW_FMU_LIB";

/// The environment variable `bash tests/run` sets after packaging: a test that needs the packaged
/// FMUs fails without them instead of skipping.
pub const REQUIRE_PACKAGED_ENV: &str = "LEADSCREW_REQUIRE_PACKAGED";

/// The workspace root (this crate is `crates/testkit` in it).
pub fn workspace_root() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.ancestors()
        .nth(2)
        .unwrap_or_else(|| panic!("{} is not two folders deep", here.display()))
        .to_path_buf()
}

/// Cargo's target folder. For a binary cargo built (a test, a benchmark, an example) it is the
/// nearest folder above the executable that holds cargo's `CACHEDIR.TAG`, so that
/// `CARGO_TARGET_DIR` and `--target-dir` need no guessing. Otherwise `CARGO_TARGET_DIR` (relative
/// to the current folder, as cargo reads it), else `target/` in the workspace root.
pub fn target_dir() -> PathBuf {
    if let Some(dir) = std::env::current_exe().ok().and_then(|exe| {
        exe.ancestors()
            .skip(1)
            .find(|d| d.join("CACHEDIR.TAG").is_file())
            .map(Path::to_path_buf)
    }) {
        return dir;
    }
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) if !d.is_empty() => {
            let d = PathBuf::from(d);
            if d.is_absolute() {
                d
            } else {
                std::env::current_dir().map(|c| c.join(&d)).unwrap_or(d)
            }
        }
        _ => workspace_root().join("target"),
    }
}

/// The file name of the FMU crate's shared library on this platform (`libleadscrew_fmu.so`).
pub fn library_file_name() -> std::ffi::OsString {
    libloading::library_filename("leadscrew_fmu")
}

/// The shared library built by the cargo invocation that built the running test: cargo compiles
/// the FMU crate's cdylib and rlib in one rustc run, into `deps/` next to the test executable,
/// whenever a test links the rlib. So a test that loads this file tests the very build it links
/// in-process. `None` if the running executable has no such neighbour.
pub fn built_library() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?;
    [dir.to_path_buf(), dir.parent()?.join("deps")]
        .into_iter()
        .map(|d| d.join(library_file_name()))
        .find(|p| p.is_file())
}

/// The shared library the C-ABI tests load: the file named by `LEADSCREW_FMU_LIB` if set, else
/// [`built_library`].
pub fn library() -> Result<PathBuf, String> {
    if let Some(p) = std::env::var_os(LIB_ENV) {
        return Ok(PathBuf::from(p));
    }
    built_library().ok_or_else(|| {
        format!(
            "no {} next to {}: a test binary of the leadscrew-fmu package finds the library cargo \
             built for it in deps/; elsewhere set {LIB_ENV}",
            Path::new(&library_file_name()).display(),
            std::env::current_exe()
                .map(|p| p.display().to_string())
                .unwrap_or_default()
        )
    })
}

/// Where the packaging step (`cargo run --release -p packaging`) writes the FMUs.
pub fn fmu_dir() -> PathBuf {
    target_dir().join("fmu")
}

/// The packaged FMU of `kind`, `target/fmu/<identifier>.fmu` (it may not exist).
pub fn packaged_fmu(kind: ModelKind) -> PathBuf {
    fmu_dir().join(format!("{}.fmu", kind.def().identifier))
}

/// The packaged FMU of `kind` for the test `test`, which checks the shipped file. If it is
/// missing: `None` after printing (to stderr, uncaptured) that the test was skipped and that `bash tests/run` packages
/// first and runs it; a panic instead when `LEADSCREW_REQUIRE_PACKAGED` is set (`tests/run` sets
/// it, so that nothing is skipped there).
pub fn packaged_fmu_or_skip(kind: ModelKind, test: &str) -> Option<PathBuf> {
    let path = packaged_fmu(kind);
    if path.is_file() {
        return Some(path);
    }
    if std::env::var_os(REQUIRE_PACKAGED_ENV).is_some() {
        panic!(
            "{test}: {} is missing although {REQUIRE_PACKAGED_ENV} is set: the packaging step \
             (`cargo run --release -p packaging`) did not write it",
            path.display()
        );
    }
    // Straight to stderr, past the test harness's capture of print!, so that it shows.
    let _ = writeln!(
        std::io::stderr(),
        "{test}: SKIPPED: {} is missing. It checks the shipped FMU: `bash tests/run` packages the \
         FMUs first and runs it (or run `cargo run --release -p packaging` before cargo test).",
        path.display()
    );
    None
}

/// The committed fuzz seeds of the fuzz target `target` (`tests/fuzz/seeds/<target>`).
pub fn fuzz_seed_dir(target: &str) -> PathBuf {
    workspace_root().join("tests/fuzz/seeds").join(target)
}
