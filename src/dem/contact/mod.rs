//! Contact between cells that no intact bond joins: the narrow phase gives a contact geometry
//! ([`narrow`]), the materials give the parameters, and the law ([`law`]) turns both into a
//! force and an updated tangential history.

pub mod law;
pub mod narrow;
pub mod restitution;

pub use law::{contact_force, ContactOutput, ContactParams};
pub use narrow::{ContactGeometry, WorldPoly};
