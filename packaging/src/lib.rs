//! The packaging of the FMUs: rendering each model's `modelDescription.xml` and
//! `documentation/index.html` from the variable table ([`model_description`]). The binary
//! (`src/main.rs`) builds the shared library and zips one `.fmu` per model.

#![forbid(unsafe_code)]

pub mod model_description;
