//! The 3-D renderer: wgpu only, no UI knowledge. The UI hands it a
//! [`Camera`] and a [`Scene`] (plain data) each frame; GPU resources are made
//! once in [`SceneRenderer::new`]. Lines and points are drawn as screen-space
//! quads from one instance buffer, so line width and point size are in pixels.

use bytemuck::{Pod, Zeroable};
use eframe::wgpu;
use glam::{Mat4, Vec3};

/// An orbit camera around a target point (millimetres, Z or Y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub target: Vec3,
    /// Radians about the up axis.
    pub yaw: f32,
    /// Radians above the horizon.
    pub pitch: f32,
    pub distance: f32,
    pub fov_y: f32,
    pub up: Vec3,
}

impl Default for Camera {
    fn default() -> Self {
        Camera { target: Vec3::ZERO, yaw: 0.6, pitch: 0.35, distance: 4000.0, fov_y: 0.8, up: Vec3::Z }
    }
}

impl Camera {
    /// Unit vector from the target to the eye.
    fn eye_dir(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        if self.up == Vec3::Y { Vec3::new(cp * sy, sp, cp * cy) } else { Vec3::new(cp * cy, cp * sy, sp) }
    }

    pub fn eye(&self) -> Vec3 {
        self.target + self.eye_dir() * self.distance
    }

    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let view = Mat4::look_at_rh(self.eye(), self.target, self.up);
        let near = (self.distance * 0.01).max(1.0);
        let proj = Mat4::perspective_rh(self.fov_y, aspect.max(1e-3), near, self.distance * 20.0 + 10_000.0);
        proj * view
    }

    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-1.5, 1.5);
    }

    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(10.0, 1e6);
    }

    /// Move the target in the view plane by a screen-space delta in pixels.
    pub fn pan(&mut self, dx: f32, dy: f32, viewport_height: f32) {
        let fwd = -self.eye_dir();
        let right = fwd.cross(self.up).normalize_or_zero();
        let up = right.cross(fwd).normalize_or_zero();
        let scale = 2.0 * self.distance * (self.fov_y * 0.5).tan() / viewport_height.max(1.0);
        self.target += (-right * dx + up * dy) * scale;
    }

    /// Look at a bounding box so all of it is in view.
    pub fn frame_box(&mut self, min: Vec3, max: Vec3) {
        self.target = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(100.0);
        self.distance = radius / (self.fov_y * 0.5).tan() * 1.1;
    }

    /// Screen position (pixels from the top-left of the viewport) of a point.
    pub fn project(&self, p: Vec3, width: f32, height: f32) -> Option<(f32, f32)> {
        let c = self.view_proj(width / height.max(1.0)) * p.extend(1.0);
        if c.w <= 0.0 {
            return None;
        }
        let ndc = c.truncate() / c.w;
        Some(((ndc.x * 0.5 + 0.5) * width, (0.5 - ndc.y * 0.5) * height))
    }
}

/// One primitive: a line from `a` to `b`, or a disc at `a` when `b == a` and
/// `disc` is set. Colours are RGBA 0..255.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct Primitive {
    pub a: [f32; 3],
    pub size_px: f32,
    pub b: [f32; 3],
    pub disc: f32,
    pub color: [f32; 4],
}

impl Primitive {
    pub fn line(a: Vec3, b: Vec3, width_px: f32, color: [u8; 4]) -> Primitive {
        Primitive { a: a.into(), size_px: width_px, b: b.into(), disc: 0.0, color: rgba(color) }
    }

    pub fn point(p: Vec3, size_px: f32, color: [u8; 4]) -> Primitive {
        Primitive { a: p.into(), size_px, b: p.into(), disc: 1.0, color: rgba(color) }
    }
}

fn rgba(c: [u8; 4]) -> [f32; 4] {
    [c[0] as f32 / 255.0, c[1] as f32 / 255.0, c[2] as f32 / 255.0, c[3] as f32 / 255.0]
}

/// What to draw this frame.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    pub primitives: Vec<Primitive>,
}

impl Scene {
    /// A ground grid on the plane through the origin perpendicular to `up`.
    pub fn add_grid(&mut self, up: Vec3, half_extent: f32, step: f32, color: [u8; 4]) {
        let (u, v) = if up == Vec3::Y { (Vec3::X, Vec3::Z) } else { (Vec3::X, Vec3::Y) };
        let n = (half_extent / step).ceil() as i32;
        for i in -n..=n {
            let o = i as f32 * step;
            self.primitives.push(Primitive::line(u * o - v * half_extent, u * o + v * half_extent, 1.0, color));
            self.primitives.push(Primitive::line(v * o - u * half_extent, v * o + u * half_extent, 1.0, color));
        }
    }
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Uniforms {
    view_proj: [[f32; 4]; 4],
    viewport_px: [f32; 2],
    _pad: [f32; 2],
}

const SHADER: &str = r#"
struct Uniforms { view_proj: mat4x4<f32>, viewport_px: vec2<f32>, pad: vec2<f32> };
@group(0) @binding(0) var<uniform> u: Uniforms;

struct Inst {
    @location(0) a: vec3<f32>, @location(1) size_px: f32,
    @location(2) b: vec3<f32>, @location(3) disc: f32,
    @location(4) color: vec4<f32>,
};
struct Out {
    @builtin(position) pos: vec4<f32>,
    @location(0) color: vec4<f32>,
    @location(1) local: vec2<f32>,
    @location(2) disc: f32,
};

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, inst: Inst) -> Out {
    // two triangles: corners (t along the segment, s across it)
    var ts = array<vec2<f32>, 6>(vec2(0.0,-1.0), vec2(1.0,-1.0), vec2(1.0,1.0),
                                 vec2(0.0,-1.0), vec2(1.0,1.0), vec2(0.0,1.0));
    let c = ts[vi];
    let ca = u.view_proj * vec4(inst.a, 1.0);
    let cb = u.view_proj * vec4(inst.b, 1.0);
    var out: Out;
    out.color = inst.color;
    out.disc = inst.disc;
    let half = inst.size_px * 0.5;
    if (inst.disc > 0.5) {
        let local = vec2(c.x * 2.0 - 1.0, c.y);
        let off = local * half / u.viewport_px * 2.0;
        out.pos = vec4(ca.xy + off * ca.w, ca.z, ca.w);
        out.local = local;
        return out;
    }
    let sa = ca.xy / max(ca.w, 1e-4) * u.viewport_px;
    let sb = cb.xy / max(cb.w, 1e-4) * u.viewport_px;
    var dir = sb - sa;
    if (length(dir) < 1e-4) { dir = vec2(1.0, 0.0); }
    let n = normalize(vec2(-dir.y, dir.x));
    let p = mix(ca, cb, c.x);
    let off = n * c.y * half / u.viewport_px * 2.0;
    out.pos = vec4(p.xy + off * p.w, p.z, p.w);
    out.local = vec2(0.0, c.y);
    return out;
}

@fragment
fn fs_main(in: Out) -> @location(0) vec4<f32> {
    if (in.disc > 0.5 && dot(in.local, in.local) > 1.0) { discard; }
    return in.color;
}
"#;

/// GPU resources for the scene, created once and reused every frame.
pub struct SceneRenderer {
    pipeline: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    instances: wgpu::Buffer,
    capacity: usize,
    count: u32,
}

impl SceneRenderer {
    /// `depth` must match the render pass the scene is drawn in (None for
    /// passes without a depth attachment, such as egui_kittest's).
    pub fn new(device: &wgpu::Device, color: wgpu::TextureFormat, depth: Option<wgpu::TextureFormat>) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("gapless scene"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gapless scene uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("gapless scene"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let attrs =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x3, 3 => Float32, 4 => Float32x4];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("gapless scene"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Primitive>() as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &attrs,
                })],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: depth.map(|format| wgpu::DepthStencilState {
                format,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: color,
                    blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gapless scene uniforms"),
            size: std::mem::size_of::<Uniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gapless scene uniforms"),
            layout: &bgl,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() }],
        });
        let capacity = 4096;
        let instances = Self::instance_buffer(device, capacity);
        SceneRenderer { pipeline, uniforms, bind_group, instances, capacity, count: 0 }
    }

    fn instance_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gapless scene instances"),
            size: (capacity * std::mem::size_of::<Primitive>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// Upload this frame's camera and primitives.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        camera: &Camera,
        viewport_px: [f32; 2],
        scene: &Scene,
    ) {
        let aspect = viewport_px[0] / viewport_px[1].max(1.0);
        let u = Uniforms { view_proj: camera.view_proj(aspect).to_cols_array_2d(), viewport_px, _pad: [0.0; 2] };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        if scene.primitives.len() > self.capacity {
            self.capacity = scene.primitives.len().next_power_of_two();
            self.instances = Self::instance_buffer(device, self.capacity);
        }
        queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(&scene.primitives));
        self.count = scene.primitives.len() as u32;
    }

    pub fn paint(&self, pass: &mut wgpu::RenderPass<'static>) {
        if self.count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_vertex_buffer(0, self.instances.slice(..));
        pass.draw(0..6, 0..self.count);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framed_box_projects_inside_the_viewport() {
        let mut cam = Camera::default();
        cam.frame_box(Vec3::new(-500.0, -500.0, 0.0), Vec3::new(500.0, 500.0, 1800.0));
        for p in [Vec3::new(-500.0, -500.0, 0.0), Vec3::new(500.0, 500.0, 1800.0)] {
            let (x, y) = cam.project(p, 800.0, 600.0).expect("in front of the camera");
            assert!((0.0..800.0).contains(&x) && (0.0..600.0).contains(&y), "{p} -> {x},{y}");
        }
    }
}
