//! The FMI 2.0 platform of the build host (`binaries/<folder>/<identifier>.<suffix>` inside the
//! `.fmu`) and how the shared library is built for it.
//!
//! The platform is chosen at compile time from the host the packaging binary runs on: Linux
//! x86-64 is `linux64` (`.so`), Windows x86-64 `win64` (`.dll`), macOS `darwin64` (`.dylib`).
//! On Linux the library is built with `cargo zigbuild` for the glibc baseline [`GLIBC_BASELINE`]
//! (zig links it against the symbol versions of that glibc), so that the FMUs load on older
//! distributions than the build host; elsewhere with plain `cargo build`. Either way it uses
//! the `fmu-release` profile of the workspace (release, stripped, no debug information).

/// The cargo profile of the shipped library (`[profile.fmu-release]` of the workspace).
pub const PROFILE: &str = "fmu-release";

/// The oldest glibc the Linux library is built for: the baseline of Rust's own
/// `x86_64-unknown-linux-gnu` standard library (RHEL 7 and every later distribution).
pub const GLIBC_BASELINE: &str = "2.17";

/// An FMI 2.0 platform: where its binary goes in the `.fmu` and what cargo calls it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Platform {
    /// The folder under `binaries/` (FMI 2.0, 2.3: `linux64`, `win64`, `darwin64`, ...)
    pub folder: &'static str,
    /// The library suffix the standard prescribes for it, without the dot
    pub suffix: &'static str,
    /// The file name cargo gives the `leadscrew_fmu` cdylib there
    pub cargo_library: &'static str,
    /// The Rust target triple cargo builds for (`None`: the host's default, no `--target`)
    pub triple: Option<&'static str>,
}

impl Platform {
    /// The FMI 3.0 folder of the platform under `binaries/` (`<arch>-<os>`, FMI 3.0 §2.5.1.1).
    pub fn fmi3_folder(&self) -> &'static str {
        match self.folder {
            "linux64" => "x86_64-linux",
            "win64" => "x86_64-windows",
            _ if cfg!(target_arch = "aarch64") => "aarch64-darwin",
            _ => "x86_64-darwin",
        }
    }

    /// The library's entry in an FMI 3.0 archive: `binaries/<arch>-<os>/<identifier>.<suffix>`.
    pub fn entry_fmi3(&self, identifier: &str) -> String {
        format!(
            "binaries/{}/{identifier}.{}",
            self.fmi3_folder(),
            self.suffix
        )
    }

    /// The entry of `identifier`'s library in the `.fmu`: `binaries/<folder>/<identifier>.<suffix>`.
    pub fn entry(&self, identifier: &str) -> String {
        format!("binaries/{}/{identifier}.{}", self.folder, self.suffix)
    }
}

/// Every platform the packaging knows, by folder (also what `merge` accepts under `binaries/`).
pub const PLATFORMS: &[Platform] = &[
    Platform {
        folder: "linux64",
        suffix: "so",
        cargo_library: "libleadscrew_fmu.so",
        triple: Some("x86_64-unknown-linux-gnu"),
    },
    Platform {
        folder: "win64",
        suffix: "dll",
        cargo_library: "leadscrew_fmu.dll",
        triple: None,
    },
    Platform {
        folder: "darwin64",
        suffix: "dylib",
        cargo_library: "libleadscrew_fmu.dylib",
        triple: None,
    },
];

/// The platform of the host this binary was compiled for, if the packaging supports it.
pub fn host() -> Option<Platform> {
    let folder = if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        "linux64"
    } else if cfg!(all(target_os = "windows", target_arch = "x86_64")) {
        "win64"
    } else if cfg!(target_os = "macos") {
        "darwin64"
    } else {
        return None;
    };
    PLATFORMS.iter().copied().find(|p| p.folder == folder)
}

/// The platform whose library `entry` is (`binaries/<folder>/<identifier>.<suffix>`), if it is
/// one of [`PLATFORMS`] with its suffix.
pub fn of_entry(entry: &str, identifier: &str) -> Option<Platform> {
    PLATFORMS
        .iter()
        .copied()
        .find(|p| p.entry(identifier) == entry)
}

/// Where the build puts the library: `<target>/<triple>/fmu-release/` for a build with
/// `--target`, else `<target>/fmu-release/`.
pub fn library_path(target: &std::path::Path, p: &Platform) -> std::path::PathBuf {
    let mut dir = target.to_path_buf();
    if let Some(t) = p.triple {
        dir.push(t);
    }
    dir.join(PROFILE).join(p.cargo_library)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_standards_folders_and_suffixes() {
        let pairs: Vec<(&str, &str)> = PLATFORMS.iter().map(|p| (p.folder, p.suffix)).collect();
        assert_eq!(
            pairs,
            [("linux64", "so"), ("win64", "dll"), ("darwin64", "dylib")]
        );
        assert_eq!(
            PLATFORMS[1].entry("LeadScrewBasic"),
            "binaries/win64/LeadScrewBasic.dll"
        );
        assert_eq!(
            of_entry("binaries/darwin64/X.dylib", "X").map(|p| p.folder),
            Some("darwin64")
        );
        assert_eq!(of_entry("binaries/win64/X.so", "X"), None);
    }

    #[test]
    fn host_is_known_here() {
        // the machines this workspace is tested on are Linux x86-64
        if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
            assert_eq!(host().map(|p| p.folder), Some("linux64"));
        }
    }
}
