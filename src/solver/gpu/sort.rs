//! Stable, deterministic GPU radix sort of u32 keys, producing the permutation.
//!
//! Why: the GPU solver reorders particles by cell key every step, and powder promises "same
//! scene, same bytes". A sort whose tie order depended on thread timing (global atomics, or
//! atomics for ranks) would make the particle order, and then float summation order, differ
//! between runs. This sort is an LSD radix sort with 4-bit digits over blocks of 256 keys, and
//! every quantity in it is a pure function of the input:
//!
//! 1. `radix_histogram.wgsl`: per-block digit counts (workgroup atomics only *count*, which is
//!    order-independent), stored digit-major: `hist[d * num_blocks + b]`.
//! 2. `radix_scan_blocks.wgsl` + `radix_scan_sums.wgsl`: exclusive scan of that array (chunks
//!    of 1024, then one workgroup scans the chunk totals with a carry loop, any length).
//! 3. `radix_scatter.wgsl`: each key goes to `offset[d][b] + rank`, where rank counts the
//!    earlier keys of its block with the same digit: 64 threads count 4 consecutive keys each
//!    in packed 16-bit per-digit counters, then a two-barrier raking workgroup scan of those
//!    counters adds the earlier threads. Equal keys keep their order: the sort is stable.
//!
//! The four passes share their parameter block ([`RadixParams`], `shaders/shared/radix.wgsl`)
//! and the two scan passes their workgroup scan (`shaders/shared/radix_scan.wgsl`).
//!
//! Only `ceil(key_bits / 4)` passes run. All buffers and bind groups are made once in
//! [`RadixSorter::new`]; [`RadixSorter::encode`] only records dispatches.

use crate::device::{GpuContext, dispatch_1d};
use super::params::RadixParams;
use super::shaders::assemble;
use crate::{Error, Result};

/// Keys per block (the workgroup size of the histogram pass).
const BLOCK: u32 = 256;
/// Threads per block in the scatter pass (4 keys each); `WG` in `radix_scatter.wgsl`.
const SCATTER_WG: u32 = 64;
/// Histogram entries scanned per workgroup in the first scan level.
const SCAN_CHUNK: u32 = 1024;
/// Most keys one sorter takes (keeps every u32 index arithmetic in the shaders in range).
pub const MAX_KEYS: u32 = 1 << 30;
/// Buckets per digit (4-bit digits).
const RADIX: u32 = 16;

struct DigitPass {
    histogram: wgpu::BindGroup,
    scatter: wgpu::BindGroup,
}

/// A reusable sorter for a fixed number of keys; see the module docs.
pub struct RadixSorter {
    n: u32,
    num_blocks: u32,
    num_chunks: u32,
    histogram_pipe: wgpu::ComputePipeline,
    scan_blocks_pipe: wgpu::ComputePipeline,
    scan_sums_pipe: wgpu::ComputePipeline,
    scatter_pipe: wgpu::ComputePipeline,
    scan_blocks_bg: Option<wgpu::BindGroup>,
    scan_sums_bg: Option<wgpu::BindGroup>,
    passes: Vec<DigitPass>,
    sorted_keys: wgpu::Buffer,
    permutation: wgpu::Buffer,
    // Internal buffers, owned here (the bind groups keep them alive too).
    _buffers: Vec<wgpu::Buffer>,
}

impl RadixSorter {
    /// `keys`: a STORAGE buffer of `n` u32 keys (only the low `key_bits` bits are used; higher
    /// bits are ignored for ordering but carried along into [`sorted_keys`](Self::sorted_keys)).
    /// It may be overwritten (ping-pong): with an even number of passes (`ceil(key_bits/4)`)
    /// the sorted keys end up in `keys` itself, and `sorted_keys()` returns that buffer.
    /// `key_bits` is clamped to 1..=32. `n = 0` gives a sorter whose `encode` does nothing.
    ///
    /// Errors: [`Error::Gpu`] when `n` keys exceed the device's storage-buffer binding limit
    /// or [`MAX_KEYS`]; [`Error::Internal`] when `keys` is too small or lacks STORAGE usage,
    /// or a shader or bind group fails to build.
    pub fn new(
        ctx: &GpuContext,
        keys: &wgpu::Buffer,
        n: u32,
        key_bits: u32,
    ) -> Result<RadixSorter> {
        let key_bits = key_bits.clamp(1, 32);
        let n_passes = key_bits.div_ceil(4);
        if n > MAX_KEYS {
            return Err(Error::Gpu(format!(
                "radix sort supports at most {MAX_KEYS} keys, {n} requested"
            )));
        }
        let bytes = n as u64 * 4;
        let max_binding = ctx.limits.max_storage_buffer_binding_size;
        if bytes > max_binding || bytes > ctx.limits.max_buffer_size {
            return Err(Error::Gpu(format!(
                "radix sort of {n} keys needs {bytes}-byte buffers, the GPU allows {max_binding}"
            )));
        }
        if keys.size() < bytes {
            return Err(Error::Internal(format!(
                "radix sort: keys buffer has {} bytes, {n} keys need {bytes}",
                keys.size()
            )));
        }
        if !keys.usage().contains(wgpu::BufferUsages::STORAGE) {
            return Err(Error::Internal(
                "radix sort: keys buffer lacks STORAGE usage".into(),
            ));
        }

        let pipeline = |name: &str| ctx.compute_pipeline(name, &assemble(None, name)?, "main");
        let histogram_pipe = pipeline("radix_histogram")?;
        let scan_blocks_pipe = pipeline("radix_scan_blocks")?;
        let scan_sums_pipe = pipeline("radix_scan_sums")?;
        let scatter_pipe = pipeline("radix_scatter")?;

        let num_blocks = n.div_ceil(BLOCK);
        let scan_len = num_blocks * RADIX;
        let num_chunks = scan_len.div_ceil(SCAN_CHUNK);
        let sz = |words: u32| (words.max(1) as u64) * 4;

        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let keys_tmp = ctx.storage_buffer("radix keys tmp", sz(n));
        let vals = [
            ctx.storage_buffer("radix values 0", sz(n)),
            ctx.storage_buffer("radix values 1", sz(n)),
        ];
        let hist = ctx.storage_buffer("radix histogram", sz(scan_len));
        let sums = ctx.storage_buffer("radix chunk sums", sz(num_chunks));
        let key_bufs = [keys.clone(), keys_tmp.clone()];

        let mut buffers = vec![
            keys_tmp,
            vals[0].clone(),
            vals[1].clone(),
            hist.clone(),
            sums.clone(),
        ];
        let mut passes = Vec::new();
        let (mut scan_blocks_bg, mut scan_sums_bg) = (None, None);
        if n > 0 {
            for pass in 0..n_passes {
                let shift = pass * 4;
                let bits = (key_bits - shift).min(4);
                let params = RadixParams {
                    n,
                    num_blocks,
                    shift,
                    digit_mask: (1u32 << bits) - 1,
                    first_pass: (pass == 0) as u32,
                    scan_len,
                    num_chunks,
                    _pad: 0,
                };
                let ub = ctx.uniform_buffer_init("radix params", std::slice::from_ref(&params));
                let (src, dst) = ((pass % 2) as usize, ((pass + 1) % 2) as usize);
                let histogram =
                    ctx.bind_group(&histogram_pipe, &[(0, &ub), (1, &key_bufs[src]), (2, &hist)]);
                let scatter = ctx.bind_group(
                    &scatter_pipe,
                    &[
                        (0, &ub),
                        (1, &key_bufs[src]),
                        (2, &vals[src]),
                        (3, &hist),
                        (4, &sums),
                        (5, &key_bufs[dst]),
                        (6, &vals[dst]),
                    ],
                );
                if pass == 0 {
                    scan_blocks_bg =
                        Some(ctx.bind_group(&scan_blocks_pipe, &[(0, &ub), (1, &hist), (2, &sums)]));
                    scan_sums_bg = Some(ctx.bind_group(&scan_sums_pipe, &[(0, &ub), (1, &sums)]));
                }
                buffers.push(ub);
                passes.push(DigitPass { histogram, scatter });
            }
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Internal(format!("radix sort setup: {e}")));
        }
        let out = (n_passes % 2) as usize;
        Ok(RadixSorter {
            n,
            num_blocks,
            num_chunks,
            histogram_pipe,
            scan_blocks_pipe,
            scan_sums_pipe,
            scatter_pipe,
            scan_blocks_bg,
            scan_sums_bg,
            passes,
            sorted_keys: key_bufs[out].clone(),
            permutation: vals[out].clone(),
            _buffers: buffers,
        })
    }

    /// Records all passes into `encoder` (one compute pass). After submission,
    /// [`permutation`](Self::permutation) holds for each sorted position i the ORIGINAL index
    /// of the element placed there (stable: equal keys keep original order) and
    /// [`sorted_keys`](Self::sorted_keys) holds the keys in sorted order.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        self.encode_timed(encoder, None);
    }

    /// [`RadixSorter::encode`], with GPU timestamps written at the start and end of the sort.
    pub fn encode_timed(&self, encoder: &mut wgpu::CommandEncoder, timestamps: Option<wgpu::ComputePassTimestampWrites>) {
        let (Some(scan_blocks_bg), Some(scan_sums_bg)) = (&self.scan_blocks_bg, &self.scan_sums_bg)
        else {
            return; // n == 0
        };
        let mut cpass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("radix sort"),
            timestamp_writes: timestamps,
        });
        let blocks_items = self.num_blocks * BLOCK;
        for p in &self.passes {
            cpass.set_pipeline(&self.histogram_pipe);
            cpass.set_bind_group(0, &p.histogram, &[]);
            dispatch_1d(&mut cpass, blocks_items, BLOCK);

            cpass.set_pipeline(&self.scan_blocks_pipe);
            cpass.set_bind_group(0, scan_blocks_bg, &[]);
            dispatch_1d(&mut cpass, self.num_chunks * 256, 256);

            cpass.set_pipeline(&self.scan_sums_pipe);
            cpass.set_bind_group(0, scan_sums_bg, &[]);
            cpass.dispatch_workgroups(1, 1, 1);

            cpass.set_pipeline(&self.scatter_pipe);
            cpass.set_bind_group(0, &p.scatter, &[]);
            dispatch_1d(&mut cpass, self.num_blocks * SCATTER_WG, SCATTER_WG);
        }
    }

    /// `n` u32: for each sorted position, the original index of the element now there.
    pub fn permutation(&self) -> &wgpu::Buffer {
        &self.permutation
    }

    /// `n` u32: the keys in sorted order (this is the `keys` buffer given to `new` when the
    /// number of passes is even).
    pub fn sorted_keys(&self) -> &wgpu::Buffer {
        &self.sorted_keys
    }

    /// Number of keys this sorter was built for.
    pub fn len(&self) -> u32 {
        self.n
    }

    /// Whether it was built for zero keys.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Number of 4-bit digit passes `encode` records.
    pub fn digit_passes(&self) -> u32 {
        self.passes.len() as u32
    }
}
