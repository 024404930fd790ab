//! A scene larger than the device can bind is refused with a message that names the limit,
//! before any buffer is bound (wgpu's own validation would panic at the bind group). On
//! lavapipe a storage binding holds at most 128 MiB: 100 copies of a 2000-cell rock need 155
//! MiB of bond nodes alone (`bench gpu-step --rocks 100` panicked there before this check).
//! The test uploads 16 bytes more than the adapter's storage binding limit and expects the
//! error; where the limit is beyond 1 GiB (real GPUs) it skips, since it would need that much
//! host memory.

use wgpu::BufferUsages as U;

mod common;

#[test]
fn a_buffer_beyond_the_binding_limit_is_refused_with_the_limit_named() -> Result<(), String> {
    let gpu = common::gpu()?;
    let limits = gpu.device.limits();
    let limit = limits
        .max_buffer_size
        .min(limits.max_storage_buffer_binding_size);
    if limit > 1 << 30 {
        eprintln!("binding limit {limit} B: too large to exceed in a test, skipped");
        return Ok(());
    }
    let too_big = vec![0u8; limit as usize + 16];
    match gpu.upload("nodes", &too_big, U::STORAGE) {
        Ok(_) => Err(format!(
            "{} B uploaded past a limit of {limit} B",
            too_big.len()
        )),
        Err(e) => {
            eprintln!("{e}");
            assert!(e.contains("max_storage_buffer_binding_size"), "{e}");
            assert!(e.contains("nodes") && e.contains("CPU backend"), "{e}");
            // One that fits goes up.
            let fits = vec![0u8; 1 << 20];
            gpu.upload("nodes", &fits, U::STORAGE)?;
            Ok(())
        }
    }
}
