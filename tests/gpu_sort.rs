//! GPU radix sort against `slice::sort_by_key` (stable), bit for bit.
//!
//! Why: the GPU solver's particle order comes from this sort, and powder promises "same scene,
//! same bytes", so the permutation must equal the stable CPU order exactly (not merely be a
//! valid sort) and be identical run to run. These tests need a GPU adapter: with none they
//! FAIL (CI installs lavapipe; run with `WGPU_BACKEND=vulkan`).

use powder::device::GpuContext;
use powder::solver::gpu::sort::RadixSorter;

fn ctx() -> GpuContext {
    match GpuContext::new() {
        Ok(c) => c,
        Err(e) => {
            panic!("GpuContext::new failed (these tests need a GPU adapter, e.g. lavapipe): {e}")
        }
    }
}

/// splitmix64: small deterministic generator so the tests need no extra crate.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, m: u64) -> u32 {
        (self.next() % m) as u32
    }
}

fn mask(bits: u32) -> u32 {
    if bits >= 32 {
        u32::MAX
    } else {
        (1u32 << bits) - 1
    }
}

/// Sort on the GPU; returns (permutation, sorted keys).
fn gpu_sort(ctx: &GpuContext, keys: &[u32], key_bits: u32) -> (Vec<u32>, Vec<u32>) {
    let n = keys.len() as u32;
    let buf = ctx.storage_buffer_init("test keys", keys);
    let sorter = RadixSorter::new(ctx, &buf, n, key_bits).expect("RadixSorter::new");
    run(ctx, &sorter, n)
}

fn run(ctx: &GpuContext, sorter: &RadixSorter, n: u32) -> (Vec<u32>, Vec<u32>) {
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    sorter.encode(&mut enc);
    ctx.queue.submit(Some(enc.finish()));
    let perm = ctx
        .read_buffer::<u32>(sorter.permutation(), 0, n as usize)
        .expect("read permutation");
    let sorted = ctx
        .read_buffer::<u32>(sorter.sorted_keys(), 0, n as usize)
        .expect("read keys");
    if let Some(e) = ctx.take_error() {
        panic!("GPU error during sort: {e}");
    }
    (perm, sorted)
}

/// The stable CPU reference: original indices ordered by masked key.
fn cpu_sort(keys: &[u32], key_bits: u32) -> (Vec<u32>, Vec<u32>) {
    let m = mask(key_bits);
    let mut idx: Vec<u32> = (0..keys.len() as u32).collect();
    idx.sort_by_key(|&i| keys[i as usize] & m);
    let sorted = idx.iter().map(|&i| keys[i as usize]).collect();
    (idx, sorted)
}

fn check(ctx: &GpuContext, keys: &[u32], key_bits: u32, what: &str) {
    let (perm, sorted) = gpu_sort(ctx, keys, key_bits);
    let (want_perm, want_sorted) = cpu_sort(keys, key_bits);
    if let Some(i) = (0..keys.len()).find(|&i| perm[i] != want_perm[i]) {
        panic!(
            "{what} (n={}, key_bits={key_bits}): permutation differs first at {i}: gpu {} cpu {}",
            keys.len(),
            perm[i],
            want_perm[i]
        );
    }
    assert_eq!(sorted, want_sorted, "{what}: sorted keys");
}

fn random_keys(n: usize, range: u64, seed: u64) -> Vec<u32> {
    let mut r = Rng(seed);
    (0..n).map(|_| r.below(range)).collect()
}

#[test]
fn random_with_duplicates_various_n() {
    let ctx = ctx();
    for (k, &n) in [1usize, 255, 256, 257, 10_000, 100_003].iter().enumerate() {
        // About n/8 distinct values: many duplicates, so stability is exercised.
        let range = (n as u64 / 8).max(2);
        let keys = random_keys(n, range, 17 + k as u64);
        check(&ctx, &keys, 20, "random with duplicates");
    }
}

#[test]
fn all_equal_sorted_reversed() {
    let ctx = ctx();
    let n = 10_007;
    check(&ctx, &vec![12345u32; n], 16, "all equal");
    let sorted: Vec<u32> = (0..n as u32).map(|i| i / 3).collect();
    check(&ctx, &sorted, 16, "already sorted");
    let reversed: Vec<u32> = (0..n as u32).rev().map(|i| i / 3).collect();
    check(&ctx, &reversed, 16, "reversed");
}

#[test]
fn key_bits_1_13_32() {
    let ctx = ctx();
    let n = 20_011;
    check(&ctx, &random_keys(n, 2, 1), 1, "key_bits 1");
    check(&ctx, &random_keys(n, 1 << 13, 2), 13, "key_bits 13");
    check(&ctx, &random_keys(n, 1 << 32, 3), 32, "key_bits 32");
    // Every pass count from 1 to 8 (odd and even: the result buffer alternates).
    for bits in [3u32, 4, 5, 8, 9, 12, 16, 17, 20, 21, 24, 25, 28, 29, 31] {
        check(
            &ctx,
            &random_keys(3_001, 1 << bits, bits as u64),
            bits,
            "key_bits sweep",
        );
    }
}

#[test]
fn bits_above_key_bits_are_ignored() {
    let ctx = ctx();
    // Keys carry junk above bit 13: order by the low 13 bits only, keys come back whole.
    let keys = random_keys(5_003, 1 << 32, 99);
    check(&ctx, &keys, 13, "junk high bits");
    check(&ctx, &keys, 1, "junk high bits, 1 bit");
}

#[test]
fn deterministic_and_reusable() {
    let ctx = ctx();
    let n = 100_003;
    let keys = random_keys(n, 5_000, 7);
    let (p1, s1) = gpu_sort(&ctx, &keys, 32);
    let (p2, s2) = gpu_sort(&ctx, &keys, 32);
    assert!(p1 == p2 && s1 == s2, "two sorts of the same keys differ");

    // One sorter, keys rewritten between steps (as the solver does), odd and even pass counts.
    for key_bits in [12u32, 16] {
        let buf = ctx.storage_buffer("keys", n as u64 * 4);
        let sorter = RadixSorter::new(&ctx, &buf, n as u32, key_bits).unwrap();
        for step in 0..3u64 {
            let keys = random_keys(n, 1 << key_bits, 100 + step);
            ctx.queue.write_buffer(&buf, 0, bytemuck::cast_slice(&keys));
            let (p, s) = run(&ctx, &sorter, n as u32);
            let (wp, ws) = cpu_sort(&keys, key_bits);
            assert!(
                p == wp && s == ws,
                "reused sorter, key_bits {key_bits}, step {step}"
            );
        }
    }
}

#[test]
fn describe_names_the_adapter() {
    let ctx = ctx();
    let d = ctx.describe();
    assert!(
        !d.contains('\n') && d.contains(" [") && d.contains("driver: "),
        "{d}"
    );
    eprintln!("adapter: {d}");
}

/// More than 65535 blocks of 256 keys: exercises dispatch_1d's 2-D split. One 4-bit pass.
#[test]
fn two_dimensional_dispatch() {
    let ctx = ctx();
    let n = 65_535 * 256 + 1_000;
    if (n as u64) * 4 > ctx.limits.max_storage_buffer_binding_size {
        panic!("adapter cannot bind {n} keys; lavapipe can");
    }
    let keys = random_keys(n, 16, 5);
    check(&ctx, &keys, 4, "2-D dispatch");
}

/// Timing of a 100k-key, 32-bit sort (prints; asserts nothing about speed).
#[test]
fn time_100k() {
    let ctx = ctx();
    let n = 100_000u32;
    let keys = random_keys(n as usize, 1 << 32, 11);
    let buf = ctx.storage_buffer_init("keys", &keys);
    let sorter = RadixSorter::new(&ctx, &buf, n, 32).unwrap();
    run(&ctx, &sorter, n); // warm-up
    let reps = 5;
    let t = std::time::Instant::now();
    for _ in 0..reps {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        sorter.encode(&mut enc);
        ctx.queue.submit(Some(enc.finish()));
        ctx.device
            .poll(wgpu::PollType::wait_indefinitely())
            .unwrap();
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
    eprintln!(
        "100k keys, 32 bits (8 passes): {ms:.1} ms per sort on {}",
        ctx.describe()
    );
    assert!(ctx.take_error().is_none());
}

/// GpuContext must turn wgpu errors into values, never panics.
#[test]
fn context_errors_are_values() {
    let ctx = ctx();
    let bad = ctx.compute_pipeline(
        "bad",
        "@compute @workgroup_size(1) fn main() { let x: u32 = 1.5; }",
        "main",
    );
    match bad {
        Err(powder::Error::Internal(m)) => assert!(m.contains("bad"), "{m}"),
        Err(e) => panic!("wrong error kind: {e}"),
        Ok(_) => panic!("a broken shader compiled"),
    }
    // A validation error outside any scope is recorded, not panicked on.
    let p = ctx
        .compute_pipeline(
            "one",
            "@group(0) @binding(0) var<storage, read_write> a: array<u32>;\n\
             @compute @workgroup_size(1) fn main() { a[0] = 1u; }",
            "main",
        )
        .unwrap();
    let b = ctx.storage_buffer("b", 16);
    let _bg = ctx.bind_group(&p, &[(0, &b), (1, &b)]); // binding 1 is not in the layout
    assert!(ctx.take_error().is_some(), "bad bind group not recorded");
    assert!(ctx.take_error().is_none(), "take_error must clear");
    // Reading past the end is an error.
    assert!(ctx.read_buffer::<u32>(&b, 0, 5).is_err());
    assert_eq!(ctx.read_buffer::<u32>(&b, 4, 3).unwrap(), vec![0, 0, 0]);
    // A sorter on a too-small keys buffer is refused.
    assert!(RadixSorter::new(&ctx, &b, 5, 8).is_err());
    let empty = RadixSorter::new(&ctx, &b, 0, 8).unwrap();
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    empty.encode(&mut enc);
    ctx.queue.submit(Some(enc.finish()));
    assert!(ctx.take_error().is_none());
}
