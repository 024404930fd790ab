//! Serialized FMU states (placeholder until the simulation serializes).

use super::instance::Core;

/// The bytes of `core`.
pub fn to_bytes(_core: &Core) -> Result<Vec<u8>, String> {
    Err("not yet".into())
}

/// A state from bytes made by [`to_bytes`].
pub fn from_bytes(_b: &[u8]) -> Result<Core, String> {
    Err("not yet".into())
}
