//! The integration tests, one module per file of this folder, built as one test binary:
//! each separate binary would link the whole crate (wgpu, rerun) again, which was most of
//! CI's build time. `cargo test --release NAME::` runs one file's tests.

mod common;

mod alpine_gully;
mod basal_friction;
mod bench;
mod bounded_memory;
mod check;
mod cli;
mod conservation;
mod continuity;
mod cpu_speed_invariance;
mod dam_break;
mod dfsph;
mod dimensions;
mod disordered;
mod energy;
mod gpu_sort;
mod gpu_vs_cpu;
mod gravity_current;
mod hydrostatic;
mod layering;
mod log_fuzz;
mod mixture;
mod neighbour_search;
mod parabolic_slope;
mod peaks;
mod poiseuille;
mod record_roundtrip;
mod release;
mod reliability;
mod render;
mod scene_fuzz;
mod shaders;
mod sound_speed;
mod sweep;
mod sweep_slurm;
mod taylor_green;
mod terrain;
mod terrain_2d;
mod thesis_scenes;
mod views_2d;
mod voellmy;
mod walls;
mod water_column_in_air;
