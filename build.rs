//! Build script of the FMU library: its link arguments.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    // Keep the library mapped after dlclose: the FMI 2.0 standard lets a master unload an FMU
    // while threads created by the host may still hold pointers into it.
    println!("cargo:rustc-cdylib-link-arg=-Wl,-z,nodelete");
}
