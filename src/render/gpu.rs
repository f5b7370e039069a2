//! Offscreen drawing with wgpu: an Rgba8Unorm colour target and a Depth32Float depth buffer,
//! three pipelines over one vertex stage (`shaders/render_particles.wgsl`), and a read-back
//! of the pixels. Works on Mesa lavapipe; uses the device of [`GpuContext`].

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::camera::Camera;
use crate::device::GpuContext;
use crate::{Error, Result};

const SHADER: &str = include_str!("../../shaders/render_particles.wgsl");
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Direction towards the light in view space (up, left, towards the viewer), and the ambient
/// fraction of the Lambert shade.
const LIGHT: [f32; 4] = [-0.35, 0.55, 0.76, 0.35];

/// One particle as the vertex stage reads it (20 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct Instance {
    pub center: [f32; 3],
    pub radius: f32,
    /// sRGB colour and alpha.
    pub color: [u8; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Uniforms {
    view: [[f32; 4]; 4],
    proj: [[f32; 4]; 4],
    light: [f32; 4],
    shading: [f32; 4],
}

/// What to draw, in draw order within each list: opaque spheres (front to back), then
/// translucent discs and soft splats (each back to front).
pub struct DrawLists<'a> {
    pub spheres: &'a [Instance],
    pub discs: &'a [Instance],
    pub splats: &'a [Instance],
    /// Lambert shading of the spheres (false: flat colour).
    pub shaded: bool,
    pub background: [u8; 3],
}

pub struct Gpu {
    ctx: GpuContext,
    layout: wgpu::BindGroupLayout,
    sphere: wgpu::RenderPipeline,
    disc: wgpu::RenderPipeline,
    splat: wgpu::RenderPipeline,
}

fn gpu_err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Gpu(format!("render: {what}: {e}").split_whitespace().collect::<Vec<_>>().join(" "))
}

impl Gpu {
    pub fn new(ctx: GpuContext) -> Result<Gpu> {
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render_particles"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        const ATTRS: [wgpu::VertexAttribute; 3] =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Unorm8x4];
        let buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Instance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &ATTRS,
        })];
        let make = |entry: &str, blend: Option<wgpu::BlendState>, depth_write: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(entry),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleStrip,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let sphere = make("fs_sphere", None, true);
        let disc = make("fs_disc", Some(wgpu::BlendState::ALPHA_BLENDING), false);
        let splat = make("fs_splat", Some(wgpu::BlendState::ALPHA_BLENDING), false);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Internal(format!("render pipelines: {e}")));
        }
        Ok(Gpu { ctx, layout, sphere, disc, splat })
    }

    /// One line naming the adapter.
    pub fn describe(&self) -> String {
        self.ctx.describe()
    }

    /// Draws the lists with `cam` into a `width` x `height` image; returns RGB bytes,
    /// row-major, top row first.
    pub fn draw(&self, cam: &Camera, lists: &DrawLists, width: u32, height: u32) -> Result<Vec<u8>> {
        let device = &self.ctx.device;
        let max = self.ctx.limits.max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(Error::input(format!(
                "--size {width}x{height}: this adapter draws images of 1 to {max} pixels a side; pick a smaller size"
            )));
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let extent = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let texture = |format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some("render target"),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let color = texture(COLOR_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC);
        let depth = texture(DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let color_view = color.create_view(&Default::default());
        let depth_view = depth.create_view(&Default::default());

        let uniforms = Uniforms {
            view: cam.view().to_cols_array_2d(),
            proj: cam.proj().to_cols_array_2d(),
            light: {
                let l = glam::Vec3::new(LIGHT[0], LIGHT[1], LIGHT[2]).normalize();
                [l.x, l.y, l.z, LIGHT[3]]
            },
            shading: [if lists.shaded { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0],
        };
        let ubuf = self.ctx.uniform_buffer_init("render uniforms", std::slice::from_ref(&uniforms));
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("render uniforms"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() }],
        });
        let vbuf = |list: &[Instance]| {
            (!list.is_empty()).then(|| {
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("render instances"),
                    contents: bytemuck::cast_slice(list),
                    usage: wgpu::BufferUsages::VERTEX,
                })
            })
        };
        let draws = [
            (&self.sphere, vbuf(lists.spheres), lists.spheres.len()),
            (&self.disc, vbuf(lists.discs), lists.discs.len()),
            (&self.splat, vbuf(lists.splats), lists.splats.len()),
        ];

        let row = (width as u64 * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("render readback"),
            size: row * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("render") });
        {
            let bg = lists.background.map(|c| c as f64 / 255.0);
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("render particles"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r: bg[0], g: bg[1], b: bg[2], a: 1.0 }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &bind, &[]);
            for (pipeline, buf, n) in &draws {
                if let Some(buf) = buf {
                    pass.set_pipeline(pipeline);
                    pass.set_vertex_buffer(0, buf.slice(..));
                    pass.draw(0..4, 0..*n as u32);
                }
            }
        }
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row as u32),
                    rows_per_image: Some(height),
                },
            },
            extent,
        );
        self.ctx.queue.submit(Some(enc.finish()));
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(gpu_err(&format!("out of GPU memory for a {width}x{height} image"), e));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Internal(format!("render pass: {e}")));
        }
        let rgba: Vec<u8> = self.ctx.read_buffer(&readback, 0, (row * height as u64) as usize)?;
        if let Some(e) = self.ctx.take_error() {
            return Err(gpu_err("GPU error", e));
        }
        let mut rgb = Vec::with_capacity(width as usize * height as usize * 3);
        for y in 0..height as usize {
            let line = &rgba[y * row as usize..y * row as usize + width as usize * 4];
            for px in line.chunks_exact(4) {
                rgb.extend_from_slice(&px[..3]);
            }
        }
        Ok(rgb)
    }
}
