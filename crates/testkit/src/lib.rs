//! What the tests, the benchmark and the fuzz targets share, written once:
//!
//! - [`ffi`]: the FMI 2.0 C ABI as a master sees it: the shared library loaded with dlopen
//!   ([`ffi::Api`], [`ffi::api`]) or the same functions linked ([`ffi::linked`]), the capturing
//!   logger ([`ffi::Capture`]) and one instance with its log ([`ffi::Inst`]);
//! - [`fmi2`]: the call sequences of FMI 2.0 Co-Simulation as the standard states them (which
//!   functions are allowed in which state, and the state after each call), and where this FMU
//!   departs from them;
//! - [`calls`]: driving an instance into each reachable state and calling each function there;
//! - [`me`]: the same for Model Exchange (the standard's table of §3.2.3), and a master that
//!   integrates a Model Exchange instance with state events;
//! - [`oracle`]: the closed forms (the Tustin law, ξ, check 1's steady-sliding and breakaway
//!   torques, the normal force) with the table's default parameters;
//! - [`fnv`]: FNV-1a, the checksum of a serialized FMU state;
//! - [`paths`]: the workspace, the target folder, the library cargo built, the packaged FMUs.
//!
//! The model list, identifiers, GUIDs and value references are `leadscrew_models::table`'s.
//!
//! # Which build of the library each test uses
//!
//! | who | build | why |
//! |---|---|---|
//! | `tests/basic_closed_forms.rs`, `tests/models_physics.rs`, the crafted-state and seed tests of `tests/robustness.rs` | the rlib, in process (`Instance`) | the physics and the serialization without the C ABI in between |
//! | `tests/fmi_state_machine.rs`, the rest of `tests/robustness.rs` | the cdylib of the same rustc run as that rlib, loaded with dlopen ([`paths::built_library`]: `deps/libleadscrew_fmu.so` next to the test executable; `LEADSCREW_FMU_LIB` names another) | the C ABI as a master sees it, of the very code the in-process tests link; `cargo test` builds it (it compiles the cdylib and the rlib together), so nothing has to run first |
//! | `tests/fmi_crate_import.rs` (and, outside this crate's reach, `packaging/tests` and `tests/python`) | the shipped `target/fmu/<Model>.fmu` of the packaging step (`cargo run --release -p packaging`, which runs `cargo build --release --lib -p leadscrew-fmu`) | they check the shipped files; skipped with a message when the FMUs are missing, and required (a failure) when `LEADSCREW_REQUIRE_PACKAGED` is set, as `bash tests/run` does after packaging |
//! | `benches/fmu_bench.rs` | `cargo build --profile fmu-bench --lib --features bench-counters --target-dir target/bench` (its own build; `--packaged` and `--lib` load others) | the counters and the counting allocator are not in the shipped library; the other features need their own target folder, or each switch would rebuild the FMU crate in `target/release` |
//! | the fuzz targets (`tests/fuzz`) | the rlib, linked, with the fuzzer's instrumentation | libFuzzer must see the code it runs |
//!
//! The packaged library and the test build are compiled from the same sources but are not the
//! same cargo unit: `cargo test --workspace` unifies the features of the build dependencies of
//! `leadscrew-models` with those of the dev-dependencies, so its FMU crate is another unit than
//! `cargo build -p leadscrew-fmu`'s, and the two write the same `deps/libleadscrew_fmu.so` (a
//! cdylib's file name carries no hash): running one after the other rebuilds the FMU crate.

pub mod calls;
pub mod ffi;
pub mod fmi2;
pub mod fnv;
pub mod me;
pub mod oracle;
pub mod paths;
