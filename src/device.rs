//! The wgpu device, queue and the small helpers every GPU pass uses: shared by the solver's
//! GPU path and by `render`, so neither reaches into the other.
//!
//! Why it looks like this: powder promises "same scene, same bytes", so the GPU path has to
//! fail loudly rather than silently produce something else. The instance reads
//! `WGPU_BACKEND` from the environment (tests pin `vulkan`, so lavapipe is used instead of the
//! non-bit-exact GL fallback), the device gets the adapter's own limits (large particle
//! buffers), and wgpu's default uncaptured-error handler (which panics) is replaced by one
//! that records the message, so errors come back as [`crate::Error`] values.
//!
//! # Dispatch index convention (all powder shaders)
//!
//! One-dimensional work is dispatched with [`dispatch_1d`]. When the number of workgroups
//! exceeds [`MAX_WORKGROUPS_PER_DIM`] (65535, the WebGPU minimum every adapter supports), the
//! dispatch is split into a 2-D grid `(x, y, 1)`, so a shader with `@workgroup_size(WG)` must
//! compute its linear item index and workgroup (block) index as
//!
//! ```wgsl
//! let i     = gid.x + gid.y * nwg.x * WG;   // gid = global_invocation_id, nwg = num_workgroups
//! let block = wid.x + wid.y * nwg.x;        // wid = workgroup_id
//! ```
//!
//! and must ignore items with `i >= n` (the grid can overshoot by up to one row of
//! workgroups). `block` is uniform across the workgroup, so `if (block >= n_blocks) { return; }`
//! is allowed before barriers; per-item guards must not return early before a barrier.

use std::sync::{Arc, Mutex};

use bytemuck::Pod;
use wgpu::util::DeviceExt;

use crate::{Error, Result};

/// Largest workgroup count [`dispatch_1d`] puts in one grid dimension.
pub const MAX_WORKGROUPS_PER_DIM: u32 = 65535;

/// Errors reported by wgpu outside an error scope, kept instead of panicking.
#[derive(Default)]
struct ErrorSink {
    first: Option<String>,
    more: usize,
}

/// A wgpu device and queue plus what we learnt about the adapter.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    /// The device can write GPU timestamps in compute passes (per-pass cost).
    pub timestamps: bool,
    errors: Arc<Mutex<ErrorSink>>,
    /// Bytes of the buffers made through this context (memory per particle in bench).
    allocated: std::sync::atomic::AtomicU64,
}

const NO_ADAPTER: &str = "no GPU adapter found: install Mesa's lavapipe (apt-get install \
mesa-vulkan-drivers) and set WGPU_BACKEND=vulkan, or run with --backend cpu";

/// `WGPU_ADAPTER_NAME` (substring, case-insensitive) if set, else the high-performance
/// default. Unlike `wgpu::util::initialize_adapter_from_env` this does not panic on a name
/// that matches nothing.
async fn pick_adapter(instance: &wgpu::Instance) -> Result<wgpu::Adapter> {
    if let Ok(name) = std::env::var("WGPU_ADAPTER_NAME") {
        let want = name.to_lowercase();
        let adapters = instance.enumerate_adapters(wgpu::Backends::all()).await;
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        return adapters
            .into_iter()
            .find(|a| a.get_info().name.to_lowercase().contains(&want))
            .ok_or_else(|| {
                Error::Gpu(one_line(&format!(
                    "WGPU_ADAPTER_NAME={name} matches no GPU adapter (found: {})",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                )))
            });
    }
    instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env()
                .unwrap_or(wgpu::PowerPreference::HighPerformance),
            ..Default::default()
        })
        .await
        .map_err(|_| Error::Gpu(NO_ADAPTER.to_string()))
}

/// Collapse a (possibly multi-line) message into one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

impl GpuContext {
    /// Open the adapter chosen by the environment (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME`,
    /// `WGPU_POWER_PREF`; high performance by default) and create a device with the adapter's
    /// own limits and, where the adapter has it, timestamp queries. Never panics.
    pub fn new() -> Result<GpuContext> {
        // Vulkan, Metal, DX12 (or WGPU_BACKEND): the GL fallback is neither WebGPU-compliant
        // nor bit-exact, so it is only used when asked for by name.
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::PRIMARY;
        let instance = wgpu::Instance::new(desc.with_env());
        let adapter = pollster::block_on(pick_adapter(&instance))?;
        let adapter_info = adapter.get_info();
        let limits = adapter.limits();
        // Timestamp queries only measure; asking for them changes no result.
        let features = adapter.features() & wgpu::Features::TIMESTAMP_QUERY;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("powder"),
            required_features: features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| {
            Error::Gpu(one_line(&format!(
                "could not open a device on GPU adapter '{}' ({:?}): {e}",
                adapter_info.name, adapter_info.backend
            )))
        })?;

        let errors = Arc::new(Mutex::new(ErrorSink::default()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let msg = e.to_string();
            if let Ok(mut s) = sink.lock() {
                if s.first.is_none() {
                    s.first = Some(msg);
                } else {
                    s.more += 1;
                }
            }
        }));

        Ok(GpuContext {
            device,
            queue,
            adapter_info,
            limits,
            timestamps: features.contains(wgpu::Features::TIMESTAMP_QUERY),
            errors,
            allocated: std::sync::atomic::AtomicU64::new(0),
        })
    }

    /// The first GPU error recorded since the last call (validation, out of memory, ...),
    /// with a count of any further ones. Clears the record.
    pub fn take_error(&self) -> Option<String> {
        let mut s = self.errors.lock().unwrap_or_else(|p| p.into_inner());
        let first = s.first.take()?;
        let more = std::mem::take(&mut s.more);
        Some(if more > 0 {
            format!("{first} (and {more} more GPU errors)")
        } else {
            first
        })
    }

    /// One line naming the adapter, e.g.
    /// `llvmpipe (LLVM 15.0.6, 256 bits) [Vulkan, Cpu], driver: Mesa 22.3.6`.
    pub fn describe(&self) -> String {
        let i = &self.adapter_info;
        let driver = if !i.driver_info.is_empty() {
            &i.driver_info
        } else if !i.driver.is_empty() {
            &i.driver
        } else {
            "unknown"
        };
        one_line(&format!(
            "{} [{:?}, {:?}], driver: {}",
            i.name, i.backend, i.device_type, driver
        ))
    }

    fn count(&self, bytes: u64) {
        self.allocated.fetch_add(bytes, std::sync::atomic::Ordering::Relaxed);
    }

    /// Bytes of every buffer made through this context so far (staging buffers of
    /// readbacks excluded: they live only for the copy).
    pub fn allocated_bytes(&self) -> u64 {
        self.allocated.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// An uninitialised (zeroed) storage buffer, usable as copy source and destination.
    pub fn storage_buffer(&self, label: &str, size_bytes: u64) -> wgpu::Buffer {
        self.count(size_bytes);
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size_bytes,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// A storage buffer (STORAGE | COPY_SRC | COPY_DST) holding `data`.
    pub fn storage_buffer_init<T: Pod>(&self, label: &str, data: &[T]) -> wgpu::Buffer {
        self.count(std::mem::size_of_val(data) as u64);
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(data),
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// A uniform buffer (UNIFORM | COPY_DST) holding `data` (for a single struct pass
    /// `std::slice::from_ref(&value)`). The caller keeps WGSL's uniform layout rules (16-byte
    /// struct alignment).
    pub fn uniform_buffer_init<T: Pod>(&self, label: &str, data: &[T]) -> wgpu::Buffer {
        self.count(std::mem::size_of_val(data) as u64);
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(data),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// Copy `count` elements of `T` starting at byte `offset_bytes` of `buf` (which needs
    /// COPY_SRC) back to the CPU. Submits its own copy and blocks until it is done, so every
    /// earlier submission has finished too.
    pub fn read_buffer<T: Pod>(
        &self,
        buf: &wgpu::Buffer,
        offset_bytes: u64,
        count: usize,
    ) -> Result<Vec<T>> {
        let elem = std::mem::size_of::<T>() as u64;
        let bytes = elem * count as u64;
        if count == 0 || elem == 0 {
            return Ok(Vec::new());
        }
        let copy_size = bytes.div_ceil(wgpu::COPY_BUFFER_ALIGNMENT) * wgpu::COPY_BUFFER_ALIGNMENT;
        if !offset_bytes.is_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT) || offset_bytes + copy_size > buf.size()
        {
            return Err(Error::Internal(format!(
                "read_buffer: {bytes} bytes at offset {offset_bytes} do not fit a {}-byte buffer \
                 (offset must be a multiple of 4, size is rounded up to 4)",
                buf.size()
            )));
        }
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("read_buffer staging"),
            size: copy_size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("read_buffer"),
            });
        enc.copy_buffer_to_buffer(buf, offset_bytes, &staging, 0, copy_size);
        self.queue.submit(Some(enc.finish()));
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Internal(format!("read_buffer: {e}")));
        }

        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(one_line(&format!("GPU wait failed: {e}"))))?;
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                return Err(Error::Gpu(one_line(&format!(
                    "mapping a GPU buffer failed: {e}"
                ))));
            }
            Err(_) => {
                return Err(Error::Gpu(
                    "mapping a GPU buffer never completed".to_string(),
                ));
            }
        }
        let out = {
            let view = staging
                .get_mapped_range(..)
                .map_err(|e| Error::Internal(format!("read_buffer: {e}")))?;
            let bytes = &view[..bytes as usize];
            // The mapped range is not guaranteed to be aligned for T: copy through a Vec<T>.
            let mut out = vec![T::zeroed(); count];
            bytemuck::cast_slice_mut::<T, u8>(&mut out).copy_from_slice(bytes);
            out
        };
        staging.unmap();
        Ok(out)
    }

    /// Compile `wgsl_source` and build a compute pipeline for `entry` with an automatic
    /// layout (bind group 0 is then exactly the bindings the entry point uses). WGSL parse or
    /// validation errors come back as [`Error::Internal`] with wgpu's message.
    pub fn compute_pipeline(
        &self,
        label: &str,
        wgsl_source: &str,
        entry: &str,
    ) -> Result<wgpu::ComputePipeline> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(wgsl_source.into()),
            });
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
        match pollster::block_on(scope.pop()) {
            None => Ok(pipeline),
            Some(e) => Err(Error::Internal(format!(
                "compute pipeline '{label}' ({entry}): {e}"
            ))),
        }
    }

    /// A bind group for group 0 of `pipeline` (auto layout), each buffer bound whole at the
    /// binding number it is paired with: `(n, buffer)` fills `@group(0) @binding(n)` of the
    /// shader. The numbers are written next to the buffers, so a binding list cannot shift
    /// by one when a shader's declarations change. Errors (a binding the entry point does
    /// not use or misses, wrong usage) are recorded for [`GpuContext::take_error`].
    pub fn bind_group(
        &self,
        pipeline: &wgpu::ComputePipeline,
        bindings: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        let layout = pipeline.get_bind_group_layout(0);
        let entries: Vec<wgpu::BindGroupEntry> = bindings
            .iter()
            .map(|&(binding, buffer)| wgpu::BindGroupEntry {
                binding,
                resource: buffer.as_entire_binding(),
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &layout,
            entries: &entries,
        })
    }
}

/// The workgroup grid `(x, y)` that [`dispatch_1d`] uses for `n_items` items: enough
/// workgroups of size `workgroup` to cover them, split over two dimensions when there are more
/// than [`MAX_WORKGROUPS_PER_DIM`]. `(0, 0)` when there is nothing to do. Covers up to
/// 65535² workgroups (beyond that `y` exceeds the limit and wgpu reports a validation error).
pub fn grid_1d(n_items: u32, workgroup: u32) -> (u32, u32) {
    let groups = n_items.div_ceil(workgroup.max(1));
    if groups == 0 {
        return (0, 0);
    }
    let y = groups.div_ceil(MAX_WORKGROUPS_PER_DIM);
    let x = groups.div_ceil(y);
    (x, y)
}

/// Dispatch enough workgroups of size `workgroup` for `n_items` one-dimensional items.
///
/// Convention (see the module docs): the grid may be 2-D, so shaders compute
/// `i = gid.x + gid.y * num_workgroups.x * WG` (and the workgroup index
/// `wid.x + wid.y * num_workgroups.x`), skipping `i >= n`. Nothing is dispatched for 0 items.
pub fn dispatch_1d(pass: &mut wgpu::ComputePass, n_items: u32, workgroup: u32) {
    let (x, y) = grid_1d(n_items, workgroup);
    if x > 0 {
        pass.dispatch_workgroups(x, y, 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_covers_and_fits() {
        for &(n, wg) in &[
            (0u32, 256u32),
            (1, 256),
            (256, 256),
            (257, 256),
            (65535 * 256, 256),
            (65535 * 256 + 1, 256),
            (u32::MAX, 256),
            (1_000_000, 64),
        ] {
            let (x, y) = grid_1d(n, wg);
            assert!(x <= MAX_WORKGROUPS_PER_DIM && y <= MAX_WORKGROUPS_PER_DIM);
            let groups = n.div_ceil(wg) as u64;
            assert!(x as u64 * y as u64 >= groups, "n={n} wg={wg}");
            // at most one row of overshoot
            assert!((x as u64) * (y as u64) < groups + x as u64 || groups == 0);
        }
    }
}
