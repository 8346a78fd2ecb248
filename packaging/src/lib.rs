//! The packaging of the FMUs: rendering each model's `modelDescription.xml` and
//! `documentation/index.html` from the variable table ([`model_description`]), the platform of
//! the build host and how its library is built ([`platform`]), and the `.fmu` archive itself,
//! with the merge of binaries packaged on several hosts ([`fmu`]). The binary (`src/main.rs`)
//! builds the shared library and zips one `.fmu` per model.

#![forbid(unsafe_code)]

pub mod fmu;
pub mod model_description;
pub mod platform;
