//! The value storage of one instance: every variable of the table (parameters, inputs,
//! outputs) in arrays indexed by value reference, one array per FMI base type.

use crate::table::{Start, MAX_VR};
use crate::ModelKind;

/// Length of each value array: every value reference of the table indexes it.
pub const NV: usize = MAX_VR as usize + 1;

/// The values of all variables, indexed by value reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Values {
    /// Reals
    pub real: [f64; NV],
    /// Integers and enumerations
    pub int: [i32; NV],
    /// Booleans
    pub boolean: [bool; NV],
}

impl Values {
    /// The start values of `kind`'s variables (zero where none is given).
    pub fn start(kind: ModelKind) -> Values {
        let mut v = Values {
            real: [0.0; NV],
            int: [0; NV],
            boolean: [false; NV],
        };
        for d in kind.variables() {
            let i = d.vr as usize;
            match d.start {
                Some(Start::Real(x)) => v.real[i] = x,
                Some(Start::Integer(x)) => v.int[i] = x as i32,
                Some(Start::Boolean(b)) => v.boolean[i] = b,
                None => {}
            }
        }
        v
    }
}
