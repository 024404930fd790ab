//! The GPU backend on wgpu (WGSL kernels in `shaders/`). On the device everything is f32; the
//! CPU engine (f64) is the reference each kernel is tested against. [`context`] finds an
//! adapter (or says why there is none) and moves arrays; [`bond_laws`] runs the five bond laws.

pub mod bond_laws;
pub mod context;
pub mod engine;
pub mod layout;
pub mod select;
mod upload;
pub mod walls;
