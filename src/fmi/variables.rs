//! The FMU's variables as modelDescription.xml declares them: `build.rs` turns the XML into
//! the constants `VR_*` and the table [`VARIABLES`], so the code and the XML cannot disagree.

/// Type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// fmi3Float64.
    Float64,
    /// fmi3Boolean.
    Boolean,
    /// fmi3UInt64.
    UInt64,
    /// fmi3Int32.
    Int32,
    /// fmi3String.
    String,
}

/// Start values of a variable, as declared.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// No start value (outputs, the independent variable).
    None,
    /// Float64 start values.
    Float64(&'static [f64]),
    /// Boolean start values.
    Boolean(&'static [bool]),
    /// UInt64 start values.
    UInt64(&'static [u64]),
    /// Int32 start values.
    Int32(&'static [i32]),
    /// String start values.
    String(&'static [&'static str]),
}

/// One variable of modelDescription.xml.
#[derive(Clone, Copy, Debug)]
pub struct VariableInfo {
    /// Name.
    pub name: &'static str,
    /// Value reference.
    pub vr: u32,
    /// Type.
    pub kind: Kind,
    /// Causality (`input`, `output`, `parameter`, `independent`).
    pub causality: &'static str,
    /// Variability (`continuous`, `discrete`, `fixed`, `tunable`).
    pub variability: &'static str,
    /// Number of scalar values (product of the fixed dimensions; 1 for a scalar).
    pub len: u64,
    /// Start values.
    pub start: Start,
    /// Declared minimum, in the variable's unit.
    pub min: Option<f64>,
    /// Declared maximum, in the variable's unit.
    pub max: Option<f64>,
    /// Unit name (from the declared type).
    pub unit: Option<&'static str>,
}

include!(concat!(env!("OUT_DIR"), "/fmi_variables.rs"));

/// The variable with value reference `vr`.
pub fn by_vr(vr: u32) -> Option<&'static VariableInfo> {
    VARIABLES.iter().find(|v| v.vr == vr)
}

/// The variable called `name`.
pub fn by_name(name: &str) -> Option<&'static VariableInfo> {
    VARIABLES.iter().find(|v| v.name == name)
}

/// The Float64 start values of `name` (empty when it has none).
pub fn float_start(name: &str) -> &'static [f64] {
    match by_name(name).map(|v| v.start) {
        Some(Start::Float64(s)) => s,
        _ => &[],
    }
}

/// The String start value of `name` (empty when it has none).
pub fn string_start(name: &str) -> &'static str {
    match by_name(name).map(|v| v.start) {
        Some(Start::String(s)) => s.first().copied().unwrap_or(""),
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_the_xml() {
        // Read the XML independently of build.rs: every name and value reference in the
        // table appears in the file as one element's attributes.
        let xml = include_str!("../../modelDescription.xml");
        for v in VARIABLES {
            let tag = format!("name=\"{}\" valueReference=\"{}\"", v.name, v.vr);
            assert!(xml.contains(&tag), "{tag} not in modelDescription.xml");
        }
        let declared = xml.split("<ModelStructure>").next().unwrap_or("");
        assert_eq!(
            declared.matches("valueReference=\"").count(),
            VARIABLES.len()
        );
        assert_eq!(by_name("psd").map(|v| v.len), Some(10));
        assert_eq!(float_start("sieveSizes").len(), 10);
        assert_eq!(by_vr(VR_CSS).map(|v| v.unit), Some(Some("mm")));
        assert!(INSTANTIATION_TOKEN.starts_with('{'));
    }
}
