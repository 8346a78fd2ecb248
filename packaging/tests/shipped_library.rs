//! The library inside the packaged FMUs, read as an ELF file (with the `object` crate, not with
//! the build's own tools): stripped (no symbol table, no debug information), linked against
//! glibc symbol versions no newer than the baseline `GLIBC_BASELINE`, so that it loads on the
//! distributions of that glibc and later, and exporting every fmi2 function of the
//! Co-Simulation interface and every function of FMI 3.0's `fmi3Functions.h`. And the merge of FMUs packaged on several hosts, with a fake
//! second platform.

use leadscrew_models::ModelKind;
use leadscrew_testkit::paths::packaged_fmu_or_skip;
use object::read::elf::{ElfFile64, FileHeader as _};
use object::{Object as _, ObjectSection as _, ObjectSymbol as _};
use packaging::fmu;
use packaging::platform::{self, GLIBC_BASELINE};
use std::process::Command;

/// Every function of FMI 3.0's `fmi3Functions.h`, in its order: the library exports them all
/// (those that do not apply answer fmi3Error).
const FMI3_FUNCTIONS: &[&str] = &[
    "fmi3GetVersion",
    "fmi3SetDebugLogging",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterEventMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt8",
    "fmi3GetUInt8",
    "fmi3GetInt16",
    "fmi3GetUInt16",
    "fmi3GetInt32",
    "fmi3GetUInt32",
    "fmi3GetInt64",
    "fmi3GetUInt64",
    "fmi3GetBoolean",
    "fmi3GetString",
    "fmi3GetBinary",
    "fmi3GetClock",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt8",
    "fmi3SetUInt8",
    "fmi3SetInt16",
    "fmi3SetUInt16",
    "fmi3SetInt32",
    "fmi3SetUInt32",
    "fmi3SetInt64",
    "fmi3SetUInt64",
    "fmi3SetBoolean",
    "fmi3SetString",
    "fmi3SetBinary",
    "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives",
    "fmi3DoStep",
    "fmi3ActivateModelPartition",
];

/// The 2.0 Co-Simulation functions a library must export (FMI 2.0, 2.1 and 4.2).
const FMI2_FUNCTIONS: &[&str] = &[
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// "2.17" → (2, 17)
fn version(v: &str) -> (u32, u32) {
    let (a, b) = v.split_once('.').unwrap_or((v, "0"));
    let b = b.split('.').next().unwrap_or("0");
    (a.parse().unwrap_or(0), b.parse().unwrap_or(0))
}

/// The versions `GLIBC_x.y` the library needs (its `.gnu.version_r` entries).
fn glibc_versions(bytes: &[u8]) -> Vec<(u32, u32)> {
    let elf = ElfFile64::<object::Endianness>::parse(bytes).expect("an ELF64 file");
    let endian = elf.endian();
    let header = elf.elf_header();
    let sections = header.sections(endian, bytes).expect("section table");
    let mut out = Vec::new();
    if let Some((mut verneed, link)) = sections.gnu_verneed(endian, bytes).expect("verneed") {
        let strings = sections.strings(endian, bytes, link).expect("strings");
        while let Some((_, mut aux)) = verneed.next().expect("verneed entry") {
            while let Some(a) = aux.next().expect("vernaux entry") {
                let name = a.name(endian, strings).expect("name");
                let name = String::from_utf8_lossy(name);
                if let Some(v) = name.strip_prefix("GLIBC_") {
                    if v.chars().next().is_some_and(|c| c.is_ascii_digit()) {
                        out.push(version(v));
                    }
                }
            }
        }
    }
    out
}

#[test]
fn the_shipped_library_is_stripped_exports_fmi2_and_needs_an_old_glibc() {
    let Some(path) = packaged_fmu_or_skip(ModelKind::Basic, "the_shipped_library_is_stripped")
    else {
        return;
    };
    let host = platform::host().expect("a known platform");
    if host.folder != "linux64" {
        return; // the ELF checks are Linux's
    }
    let entries = fmu::read(&path).expect("readable .fmu");
    let lib = &entries[&host.entry("LeadScrewBasic")];

    let elf = object::File::parse(lib.as_slice()).expect("an object file");
    let sections: Vec<String> = elf
        .sections()
        .filter_map(|s| s.name().ok().map(str::to_string))
        .collect();
    assert!(
        !sections
            .iter()
            .any(|s| s == ".symtab" || s.starts_with(".debug")),
        "not stripped: {sections:?}"
    );
    assert!(
        lib.len() < 3_000_000,
        "{} bytes: a stripped library is about 1 MB",
        lib.len()
    );
    let exported: Vec<String> = elf
        .dynamic_symbols()
        .filter(|s| s.is_definition() && s.is_global())
        .filter_map(|s| s.name().ok().map(str::to_string))
        .collect();
    for f in FMI2_FUNCTIONS {
        assert!(exported.iter().any(|e| e == f), "{f} is not exported");
    }
    for f in FMI3_FUNCTIONS {
        assert!(exported.iter().any(|e| e == f), "{f} is not exported");
    }
    // the FMI 3.0 archive of the model carries the same library, in FMI 3.0's folder
    let name = path.file_name().expect("a file name");
    let path3 = path
        .parent()
        .and_then(|d| d.parent())
        .expect("target/fmu")
        .join("fmu3")
        .join(name);
    let entries3 = fmu::read(&path3).expect("readable FMI 3.0 .fmu");
    assert_eq!(&entries3[&host.entry_fmi3("LeadScrewBasic")], lib);

    let versions = glibc_versions(lib);
    assert!(!versions.is_empty(), "no GLIBC symbol versions found");
    let newest = versions.iter().max().copied().unwrap_or((0, 0));
    assert!(
        newest <= version(GLIBC_BASELINE),
        "the library needs GLIBC_{}.{}, newer than the baseline {GLIBC_BASELINE}: package with cargo-zigbuild (see packaging/src/platform.rs)",
        newest.0,
        newest.1
    );
    // the same answer from binutils' objdump, where the machine has it
    let file = std::env::temp_dir().join(format!("leadscrew-{}.so", std::process::id()));
    std::fs::write(&file, lib).expect("temp file");
    if let Ok(out) = Command::new("objdump").arg("-T").arg(&file).output() {
        assert!(out.status.success(), "objdump -T failed");
        let text = String::from_utf8_lossy(&out.stdout);
        let seen: Vec<(u32, u32)> = text
            .split(|c: char| c.is_whitespace() || c == '(' || c == ')')
            .filter_map(|w| w.strip_prefix("GLIBC_"))
            .filter(|v| v.chars().next().is_some_and(|c| c.is_ascii_digit()))
            .map(version)
            .collect();
        assert_eq!(seen.iter().max(), Some(&newest), "objdump -T disagrees");
    }
    let _ = std::fs::remove_file(&file);
}

#[test]
fn fmus_packaged_on_several_hosts_merge_into_one() {
    let Some(path) = packaged_fmu_or_skip(ModelKind::Basic, "fmus_packaged_on_several_hosts_merge")
    else {
        return;
    };
    let host = platform::host().expect("a known platform");
    let here = fmu::read(&path).expect("readable .fmu");
    // the same FMU as another host packages it: its library in another platform's folder
    let other = platform::PLATFORMS
        .iter()
        .find(|p| p.folder != host.folder)
        .expect("another platform");
    let fake = b"MZ: a library built on another host".to_vec();
    let mut there = here.clone();
    there.remove(&host.entry("LeadScrewBasic"));
    there.insert(other.entry("LeadScrewBasic"), fake.clone());

    let merged = fmu::merge(&[
        ("here".into(), here.clone()),
        ("there".into(), there.clone()),
    ])
    .expect("merge");
    assert_eq!(
        merged[&host.entry("LeadScrewBasic")],
        here[&host.entry("LeadScrewBasic")]
    );
    assert_eq!(merged[&other.entry("LeadScrewBasic")], fake);
    for (name, bytes) in &here {
        if !name.starts_with("binaries/") {
            assert_eq!(&merged[name], bytes, "{name}");
        }
    }
    assert_eq!(merged.len(), here.len() + 1);

    // through the binary, as a user merges: the same archive
    let dir = std::env::temp_dir().join(format!("leadscrew-merge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let there_path = dir.join("there.fmu");
    fmu::write(&there_path, &there).expect("write");
    let out = dir.join("LeadScrewBasic.fmu");
    let status = Command::new(env!("CARGO_BIN_EXE_packaging"))
        .arg("merge")
        .arg(&out)
        .arg(&path)
        .arg(&there_path)
        .status()
        .expect("run packaging merge");
    assert!(status.success());
    let read = fmu::read(&out).expect("merged .fmu");
    assert_eq!(read, merged);

    // refused: two different builds for one platform, another FMU, a foreign binary
    let mut twice = there.clone();
    twice.insert(host.entry("LeadScrewBasic"), b"another build".to_vec());
    let e = fmu::merge(&[("here".into(), here.clone()), ("twice".into(), twice)]).unwrap_err();
    assert!(e.contains("two different builds for one platform"), "{e}");
    let mut foreign = there.clone();
    foreign.insert(
        fmu::MODEL_DESCRIPTION.into(),
        b"<fmiModelDescription guid=\"{another}\"/>".to_vec(),
    );
    let e = fmu::merge(&[("here".into(), here.clone()), ("foreign".into(), foreign)]).unwrap_err();
    assert!(e.contains("same GUID"), "{e}");
    let mut odd = there;
    odd.insert("binaries/linux64/Other.so".into(), b"?".to_vec());
    let e = fmu::merge(&[("here".into(), here), ("odd".into(), odd)]).unwrap_err();
    assert!(e.contains("no library of LeadScrewBasic"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
