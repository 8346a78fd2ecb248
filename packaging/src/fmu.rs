//! The `.fmu` archive: writing one ([`write()`]), reading one back ([`read()`]) and merging the
//! binaries that several build hosts packaged into one archive ([`merge`]).
//!
//! An archive is a zip (deflate) of `modelDescription.xml`, `binaries/<platform>/<identifier>.<suffix>`
//! for each platform it carries, and the documentation. Entries are written in name order with a
//! fixed time stamp, so that the same inputs give the same bytes.

use crate::platform::{self, Platform};
use std::collections::BTreeMap;
use std::io::{Read as _, Write as _};
use std::path::Path;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipArchive, ZipWriter};

/// The entries of an archive, by name.
pub type Entries = BTreeMap<String, Vec<u8>>;

/// The model description's entry.
pub const MODEL_DESCRIPTION: &str = "modelDescription.xml";

/// The archive of one model: its model description, its documentation and the library of
/// `platform`.
pub fn entries(
    identifier: &str,
    xml: &str,
    html: &str,
    platform: &Platform,
    library: &[u8],
) -> Entries {
    entries_at(xml, html, platform.entry(identifier), library)
}

/// The FMI 3.0 archive of one model: as [`entries`], with the library in FMI 3.0's platform
/// folder (`binaries/x86_64-linux/`, ...).
pub fn entries_fmi3(
    identifier: &str,
    xml: &str,
    html: &str,
    platform: &Platform,
    library: &[u8],
) -> Entries {
    entries_at(xml, html, platform.entry_fmi3(identifier), library)
}

fn entries_at(xml: &str, html: &str, library_entry: String, library: &[u8]) -> Entries {
    Entries::from([
        (MODEL_DESCRIPTION.to_string(), xml.as_bytes().to_vec()),
        (library_entry, library.to_vec()),
        (
            "documentation/index.html".to_string(),
            html.as_bytes().to_vec(),
        ),
        (
            "documentation/licenses/LICENSE.txt".to_string(),
            include_bytes!("../../LICENSE").to_vec(),
        ),
    ])
}

/// Writes `entries` to `path` (through a temporary file next to it, renamed at the end).
pub fn write(path: &Path, entries: &Entries) -> Result<(), String> {
    let tmp = path.with_extension("fmu.part");
    let file =
        std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default());
    let mut zip = ZipWriter::new(file);
    for (name, bytes) in entries {
        let mode = if name.starts_with("binaries/") {
            0o755
        } else {
            0o644
        };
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

/// Every entry of the archive at `path`.
pub fn read(path: &Path) -> Result<Entries, String> {
    let file =
        std::fs::File::open(path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    let mut zip =
        ZipArchive::new(file).map_err(|e| format!("{} is no zip archive: {e}", path.display()))?;
    let mut out = Entries::new();
    for i in 0..zip.len() {
        let mut f = zip
            .by_index(i)
            .map_err(|e| format!("{}: entry {i}: {e}", path.display()))?;
        if f.is_dir() {
            continue;
        }
        let name = f.name().to_string();
        let mut bytes = Vec::new();
        f.read_to_end(&mut bytes)
            .map_err(|e| format!("{}: cannot read {name}: {e}", path.display()))?;
        out.insert(name, bytes);
    }
    Ok(out)
}

/// The `modelIdentifier` of `<CoSimulation>` in a model description (the name of its libraries).
fn model_identifier(xml: &str) -> Option<&str> {
    let cs = &xml[xml.find("<CoSimulation")?..];
    let rest = &cs[cs.find("modelIdentifier=\"")? + "modelIdentifier=\"".len()..];
    rest.split('"').next()
}

/// One archive with the binaries of every one of `parts` (the `.fmu` files of one model, each
/// packaged on another host). They must be the same FMU: byte-identical model descriptions
/// (hence one GUID) and the same entries outside `binaries/`; each platform's library may
/// come from one part only, or be byte-identical in those that carry it. Every library must be
/// `binaries/<platform>/<modelIdentifier>.<suffix>` of a platform the packaging knows.
pub fn merge(parts: &[(String, Entries)]) -> Result<Entries, String> {
    let Some((first_name, first)) = parts.first() else {
        return Err("merge needs at least one .fmu".into());
    };
    let xml = first
        .get(MODEL_DESCRIPTION)
        .ok_or_else(|| format!("{first_name} has no {MODEL_DESCRIPTION}"))?;
    let text = std::str::from_utf8(xml)
        .map_err(|e| format!("{first_name}: {MODEL_DESCRIPTION} is not UTF-8: {e}"))?;
    let identifier = model_identifier(text)
        .ok_or_else(|| format!("{first_name}: {MODEL_DESCRIPTION} has no modelIdentifier"))?;
    let mut out = Entries::new();
    let mut origin: BTreeMap<String, &str> = BTreeMap::new();
    for (name, entries) in parts {
        if entries.get(MODEL_DESCRIPTION) != Some(xml) {
            return Err(format!(
                "{name}: its {MODEL_DESCRIPTION} differs from the one of {first_name}: only \
                 packagings of the same sources (the same GUID) can be merged"
            ));
        }
        for (entry, bytes) in entries {
            if entry.starts_with("binaries/") && platform::of_entry(entry, identifier).is_none() {
                return Err(format!(
                    "{name}: {entry} is no library of {identifier} for a known platform (binaries/<{}>/{identifier}.<so|dll|dylib>)",
                    platform::PLATFORMS
                        .iter()
                        .map(|p| p.folder)
                        .collect::<Vec<_>>()
                        .join("|")
                ));
            }
            match out.get(entry) {
                Some(have) if have != bytes => {
                    return Err(format!(
                        "{name} and {}: {entry} differs: {}",
                        origin.get(entry).copied().unwrap_or("?"),
                        if entry.starts_with("binaries/") {
                            "two different builds for one platform; keep one"
                        } else {
                            "only packagings of the same sources can be merged"
                        }
                    ));
                }
                Some(_) => {}
                None => {
                    if !entry.starts_with("binaries/") && !first.contains_key(entry) {
                        return Err(format!(
                            "{name}: {entry} is not in {first_name}: only packagings of the same sources can be merged"
                        ));
                    }
                    out.insert(entry.clone(), bytes.clone());
                    origin.insert(entry.clone(), name);
                }
            }
        }
        for entry in first.keys().filter(|e| !e.starts_with("binaries/")) {
            if !entries.contains_key(entry) {
                return Err(format!(
                    "{name}: {entry} of {first_name} is missing: only packagings of the same sources can be merged"
                ));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifier_of_the_co_simulation_element() {
        let xml = "<fmiModelDescription modelName=\"A\">\n<CoSimulation\n  modelIdentifier=\"LeadScrewBasic\"/>";
        assert_eq!(model_identifier(xml), Some("LeadScrewBasic"));
        assert_eq!(model_identifier("<fmiModelDescription/>"), None);
    }
}
