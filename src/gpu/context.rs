//! The device the crate draws with: its own headless one, or an application's.

use super::probed::Probe;
use crate::error::check_data_len;
use crate::{Error, Result};
use crate::{GpuError, ProgramError};
use std::future::Future;
use std::sync::{Arc, Mutex};

/// The texture format of every framebuffer and texture the crate uses: the paper's
/// 8 bits per channel.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Bytes per texel of [`FORMAT`].
pub const TEXEL_BYTES: u32 = 4;

/// A wgpu device and queue, with what the crate needs to know about the adapter.
///
/// [`Context::new_headless`] creates its own device; [`Context::from_device`] shares an
/// application's (wgpu handles are reference counted, so this is a borrow that lasts
/// as long as the `Context`: the application keeps using its device as before).
#[derive(Debug, Clone)]
pub struct Context {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter_name: String,
    backend: String,
    /// The adapter's own limits, on the crate's own device.
    adapter_limits: Option<wgpu::Limits>,
    /// On the crate's own device: errors that escaped every error scope (another
    /// thread's, a lost device), kept to be returned instead of printed.
    uncaptured: Option<Arc<Mutex<Vec<Uncaptured>>>>,
    /// The rules [`Context::probe`] measured, once measured,
    /// and how many times it ran.
    pub(crate) probe: Arc<Mutex<(Option<Probe>, u32)>>,
    /// The last readback's staging buffer, kept for the next one of the same size
    /// (a frame loop reads the same texture every frame).
    readback: Arc<Mutex<Option<wgpu::Buffer>>>,
    /// How long [`Context::wait`] waits for the GPU before [`GpuError::Timeout`].
    timeout: std::time::Duration,
    /// Set once the device is known to be lost: every later call fails at once.
    lost: Arc<Mutex<Option<String>>>,
    /// On OpenGL, where wgpu holds one context lock per device and panics when a call
    /// waits for it more than a few seconds (a long shader compile or submit on
    /// another thread), the crate's calls on the device take turns here instead,
    /// where a thread waits as long as it takes.
    serial: Option<Arc<Serial>>,
}

/// A lock that the thread holding it may take again (the crate's scoped calls nest).
#[derive(Debug, Default)]
struct Serial {
    /// The holder and how many times it holds the lock.
    state: Mutex<(Option<std::thread::ThreadId>, usize)>,
    free: std::sync::Condvar,
}

/// Holds a [`Serial`] until dropped.
struct Turn<'a>(&'a Serial);

impl Serial {
    /// The turn, waited for at most `timeout` (`None` past it: another thread held it
    /// all that time).
    fn enter(&self, timeout: std::time::Duration) -> Option<Turn<'_>> {
        let me = std::thread::current().id();
        let deadline = std::time::Instant::now() + timeout;
        let mut state = self
            .state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        loop {
            match state.0 {
                None => *state = (Some(me), 1),
                Some(holder) if holder == me => state.1 += 1,
                Some(_) => {
                    let left = deadline.checked_duration_since(std::time::Instant::now())?;
                    state = self
                        .free
                        .wait_timeout(state, left)
                        .unwrap_or_else(std::sync::PoisonError::into_inner)
                        .0;
                    continue;
                }
            }
            return Some(Turn(self));
        }
    }
}

impl Drop for Turn<'_> {
    fn drop(&mut self) {
        let mut state = self
            .0
            .state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        state.1 -= 1;
        if state.1 == 0 {
            state.0 = None;
            self.0.free.notify_one();
        }
    }
}

/// The turn-taking of a device of `backend` (only OpenGL needs one).
fn serial_for(backend: wgpu::Backend) -> Option<Arc<Serial>> {
    (backend == wgpu::Backend::Gl).then(Arc::default)
}

/// How long [`Context::wait`] waits by default: far longer than any run of the
/// crate's programs takes on a software rasterizer at the size limit.
pub const DEFAULT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(600);

/// How an adapter ranks as a choice: real GPUs first, then software rasterizers.
fn rank(device_type: wgpu::DeviceType) -> u8 {
    match device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// The most errors outside every scope a [`Context`] keeps for
/// [`Context::take_uncaptured`].
pub const UNCAPTURED_KEPT: usize = 64;

/// An error outside every scope, and the thread it was raised on.
type Uncaptured = (std::thread::ThreadId, wgpu::Error);

/// The backends the crate searches for a headless device: the primary ones (Vulkan,
/// Metal, D3D12) and OpenGL (where Mesa's softpipe and llvmpipe also run).
pub const BACKENDS: wgpu::Backends = wgpu::Backends::PRIMARY.union(wgpu::Backends::GL);

/// The environment variable that picks an adapter by a part of its name.
pub const ADAPTER_VAR: &str = "MPNOISE_ADAPTER";

fn instance() -> (wgpu::Instance, wgpu::Backends) {
    let mut desc = wgpu::InstanceDescriptor {
        backends: BACKENDS,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    }
    .with_env();
    // The crate draws no indirect calls; validating them needs compute shaders, which
    // OpenGL 3.3 adapters such as softpipe lack (the device would be lost at creation).
    desc.flags
        .remove(wgpu::InstanceFlags::VALIDATION_INDIRECT_CALL);
    let backends = desc.backends;
    (wgpu::Instance::new(desc), backends)
}

/// `backend: name` of an adapter, as errors and listings show it.
fn label(info: &wgpu::AdapterInfo) -> String {
    format!("{}: {}", info.backend, info.name)
}

/// The adapters there are, best first: real GPUs, then software rasterizers; the
/// primary backends before OpenGL.
fn adapters() -> (Vec<wgpu::Adapter>, wgpu::Backends) {
    let (instance, backends) = instance();
    let mut adapters = block_on(instance.enumerate_adapters(backends));
    adapters.sort_by_key(|a| {
        let info = a.get_info();
        (rank(info.device_type), info.backend == wgpu::Backend::Gl)
    });
    (adapters, backends)
}

/// The adapters whose `backend: name` contains `wanted` (case-insensitive).
fn matching(adapters: Vec<wgpu::Adapter>, wanted: &str) -> Vec<wgpu::Adapter> {
    let wanted = wanted.to_lowercase();
    adapters
        .into_iter()
        .filter(|a| label(&a.get_info()).to_lowercase().contains(&wanted))
        .collect()
}

/// The adapter that `MPNOISE_ADAPTER` names, if it is set and not empty.
fn wanted_adapter() -> Option<String> {
    std::env::var(ADAPTER_VAR).ok().filter(|v| !v.is_empty())
}

/// What draws a volume's layers into a 2D texture ([`Context::read_texture`]).
struct LayerDraw {
    pipeline: wgpu::RenderPipeline,
    /// The layer index, written before each layer's draw.
    index: wgpu::Buffer,
    bind: wgpu::BindGroup,
    target_view: wgpu::TextureView,
}

/// The bytes a readback of a texture of `size` and `format` gives, within
/// [`MAX_BYTES`](crate::limits::MAX_BYTES) ([`ProgramError::OutOfMemory`] otherwise).
fn readback_bytes(size: wgpu::Extent3d, format: wgpu::TextureFormat) -> Result<u64> {
    let texel = format.block_copy_size(None).unwrap_or(TEXEL_BYTES);
    let bytes = u64::from(size.width)
        .checked_mul(u64::from(size.height))
        .and_then(|n| n.checked_mul(u64::from(size.depth_or_array_layers)))
        .and_then(|n| n.checked_mul(u64::from(texel)));
    crate::limits::check_bytes(bytes)?;
    Ok(bytes.unwrap_or(u64::MAX))
}

/// What the crate asks of an adapter: WebGL 2's limits, raised to the adapter's own
/// for everything the crate uses (texture sizes, colour targets for the fused
/// outputs, buffer size for readbacks, textures and buffers per shader), so that
/// [`ProgramError::FusedTooLarge`] and the size errors come only beyond the adapter's
/// own limits.
fn requested_limits(adapter: &wgpu::Adapter, supported: &wgpu::Limits) -> wgpu::Limits {
    let mut limits = wgpu::Limits {
        max_texture_dimension_1d: supported.max_texture_dimension_1d,
        max_texture_dimension_2d: supported.max_texture_dimension_2d,
        max_texture_dimension_3d: supported.max_texture_dimension_3d,
        max_texture_array_layers: supported.max_texture_array_layers,
        max_color_attachments: supported.max_color_attachments,
        max_color_attachment_bytes_per_sample: supported.max_color_attachment_bytes_per_sample,
        max_buffer_size: supported.max_buffer_size,
        max_sampled_textures_per_shader_stage: supported.max_sampled_textures_per_shader_stage,
        max_bindings_per_bind_group: supported.max_bindings_per_bind_group,
        max_uniform_buffers_per_shader_stage: supported.max_uniform_buffers_per_shader_stage,
        ..wgpu::Limits::downlevel_webgl2_defaults().using_alignment(supported.clone())
    };
    // Read-only storage buffers where the adapter has them (the fused shaders'
    // tables). OpenGL has them only with its compute shaders (GLSL 4.30); an
    // adapter without those gets none, whatever limit it reports.
    let compute = adapter
        .get_downlevel_capabilities()
        .flags
        .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS);
    if compute {
        limits.max_storage_buffers_per_shader_stage =
            supported.max_storage_buffers_per_shader_stage.min(4);
        limits.max_storage_buffer_binding_size = supported.max_storage_buffer_binding_size;
        // An application's own compute shaders on the crate's device (a point
        // module's noise in a compute pass) get the adapter's compute limits.
        limits.max_compute_workgroup_storage_size = supported.max_compute_workgroup_storage_size;
        limits.max_compute_invocations_per_workgroup =
            supported.max_compute_invocations_per_workgroup;
        limits.max_compute_workgroup_size_x = supported.max_compute_workgroup_size_x;
        limits.max_compute_workgroup_size_y = supported.max_compute_workgroup_size_y;
        limits.max_compute_workgroup_size_z = supported.max_compute_workgroup_size_z;
        limits.max_compute_workgroups_per_dimension =
            supported.max_compute_workgroups_per_dimension;
    }
    // The fused shaders' tables in a uniform buffer, as large as the adapter allows
    // (WebGL 2's 16 KiB holds few programs' tables).
    limits.max_uniform_buffer_binding_size = supported.max_uniform_buffer_binding_size;
    limits
}

impl Context {
    /// A headless device on the adapter `MPNOISE_ADAPTER` names (a part of its name,
    /// e.g. `llvmpipe`, `softpipe` or `gl:`), else on the best adapter there is: a
    /// discrete or integrated GPU when one exists, else a software one such as Mesa's
    /// lavapipe.
    ///
    /// `WGPU_BACKEND` (e.g. `vulkan`) limits the backends searched.
    pub fn new_headless() -> Result<Self> {
        match wanted_adapter() {
            Some(name) => Self::named(&name),
            None => {
                let (adapters, backends) = adapters();
                let adapter = adapters.into_iter().next().ok_or_else(|| {
                    GpuError::NoAdapter(format!("searched backends {backends:?}"))
                })?;
                Self::on(adapter)
            }
        }
    }

    /// A headless device on the first adapter whose `backend: name` contains `name`
    /// (case-insensitive); [`GpuError::UnknownAdapter`] lists the adapters otherwise.
    pub fn named(name: &str) -> Result<Self> {
        let (all, _) = adapters();
        let names: Vec<String> = all.iter().map(|a| label(&a.get_info())).collect();
        let adapter =
            matching(all, name)
                .into_iter()
                .next()
                .ok_or_else(|| GpuError::UnknownAdapter {
                    wanted: name.to_owned(),
                    available: if names.is_empty() {
                        "none".to_owned()
                    } else {
                        names.join(", ")
                    },
                })?;
        Self::on(adapter)
    }

    /// A headless device on every adapter there is (only those `MPNOISE_ADAPTER`
    /// names, if it is set), best first: what the tests run on. An adapter that
    /// refuses a device is an error.
    pub fn all_headless() -> Result<Vec<Self>> {
        let (all, _) = adapters();
        let chosen = match wanted_adapter() {
            Some(name) => matching(all, &name),
            None => all,
        };
        chosen.into_iter().map(Self::on).collect()
    }

    fn on(adapter: wgpu::Adapter) -> Result<Self> {
        let info = adapter.get_info();
        let supported = adapter.limits();
        let limits = requested_limits(&adapter, &supported);
        // Blending into Rgba32Float targets (the precision sweep), where there is.
        let features = adapter.features() & wgpu::Features::FLOAT32_BLENDABLE;
        let (device, queue) = block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("mpnoise device"),
            required_features: features,
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|source| GpuError::RequestDevice {
            adapter: label(&info),
            source,
        })?;
        let sink = Arc::new(Mutex::new(Vec::new()));
        let errors = sink.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = errors.lock() {
                // Bounded: the oldest go first.
                if v.len() >= UNCAPTURED_KEPT {
                    v.remove(0);
                }
                v.push((std::thread::current().id(), e));
            }
        }));
        let lost: Arc<Mutex<Option<String>>> = Arc::default();
        let flag = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut v) = flag.lock() {
                *v = Some(format!("{reason:?}: {message}"));
            }
        });
        Ok(Self {
            device,
            queue,
            adapter_name: info.name,
            backend: info.backend.to_string(),
            adapter_limits: Some(supported),
            uncaptured: Some(sink),
            probe: Arc::default(),
            readback: Arc::default(),
            timeout: DEFAULT_TIMEOUT,
            lost,
            serial: serial_for(info.backend),
        })
    }

    /// Shares an application's device and queue. `adapter_name` is only used in
    /// reports; pass the adapter's `get_info().name` if you have it.
    ///
    /// The crate installs no handler on a shared device: every call it makes runs in
    /// its own error scopes, so no error of the crate's reaches the application's
    /// handler (or wgpu's default one, which panics), and a lost device is found by
    /// the crate itself ([`GpuError::DeviceLost`]).
    pub fn from_device(device: &wgpu::Device, queue: &wgpu::Queue, adapter_name: &str) -> Self {
        Self {
            device: device.clone(),
            queue: queue.clone(),
            adapter_name: adapter_name.to_owned(),
            backend: "external".to_owned(),
            adapter_limits: None,
            uncaptured: None,
            probe: Arc::default(),
            readback: Arc::default(),
            timeout: DEFAULT_TIMEOUT,
            lost: Arc::default(),
            serial: serial_for(device.adapter_info().backend),
        }
    }

    /// The adapter's own limits, on a device the crate made (whose limits are these
    /// for everything the crate uses); `None` on an application's device, whose limits
    /// are the application's choice ([`wgpu::Device::limits`]).
    pub fn adapter_limits(&self) -> Option<&wgpu::Limits> {
        self.adapter_limits.as_ref()
    }

    /// The crate's turn on the device (see `serial`), held until dropped, waited for
    /// at most the context's timeout ([`GpuError::Timeout`] past it).
    fn turn(&self) -> Result<Option<Turn<'_>>> {
        match self.serial.as_deref() {
            None => Ok(None),
            Some(serial) => match serial.enter(self.timeout) {
                Some(turn) => Ok(Some(turn)),
                None => Err(GpuError::Timeout {
                    seconds: self.timeout.as_secs_f64(),
                }
                .into()),
            },
        }
    }

    /// Drops `value` (objects of this device) during the crate's turn on the device:
    /// on OpenGL destroying a resource takes wgpu's context lock, which panics past a
    /// few seconds' wait for another thread's call, where the turn waits as long as
    /// it takes (`value` is dropped anyway where the turn is not had in the timeout).
    pub(crate) fn release<T>(&self, value: T) {
        let _turn = self.turn();
        drop(value);
    }

    /// The same context waiting at most `timeout` for the GPU ([`Context::wait`]);
    /// [`DEFAULT_TIMEOUT`] otherwise.
    pub fn with_timeout(mut self, timeout: std::time::Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// [`GpuError::DeviceLost`] if the device is lost (destroyed, reset, or removed),
    /// found without waiting on the GPU: a 4-byte buffer mapped at creation, which a
    /// lost device cannot map (the crate's own device-lost callback runs only at the
    /// next poll, and an application's device has the application's). Every scoped
    /// call ([`Context::scoped`]) checks it first, so a machine on a lost device fails
    /// at once.
    pub fn check_device(&self) -> Result<()> {
        let lost = |why: String| {
            if let Ok(mut l) = self.lost.lock() {
                l.get_or_insert_with(|| why.clone());
            }
            GpuError::DeviceLost {
                adapter: self.adapter_name.clone(),
                why,
            }
        };
        if let Some(why) = self.lost.lock().ok().and_then(|l| l.clone()) {
            return Err(lost(why).into());
        }
        let _turn = self.turn()?;
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let canary = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("mpnoise device check"),
            size: 4,
            usage: wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: true,
        });
        let mapped = canary
            .slice(..)
            .get_mapped_range()
            .map(drop)
            .map_err(|e| e.to_string());
        drop(canary);
        let _ = (block_on(validation.pop()), block_on(oom.pop()));
        mapped
            .map_err(|e| lost(format!("a buffer cannot be mapped ({e})")))
            .map_err(Into::into)
    }

    /// The device.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The adapter's name (e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`).
    pub fn adapter_name(&self) -> &str {
        &self.adapter_name
    }

    /// The backend's name (e.g. `vulkan`), or `external` for a shared device.
    pub fn backend(&self) -> &str {
        &self.backend
    }

    /// The largest texture side this device allows.
    pub fn max_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }

    /// Checks a texture size against the device's limits.
    pub fn check_size(&self, width: u32, height: u32) -> Result<()> {
        let max = self.max_side();
        if width == 0 || height == 0 || width > max || height > max {
            return Err(ProgramError::InvalidSize { width, height, max }.into());
        }
        Ok(())
    }

    /// A labelled `Rgba8Unorm` texture that can be drawn into, sampled, copied from
    /// and to.
    pub fn create_texture(&self, label: &str, width: u32, height: u32) -> Result<wgpu::Texture> {
        self.create_texture_as(label, width, height, FORMAT)
    }

    /// A labelled 3D `Rgba8Unorm` texture of `depth` slices that can be sampled,
    /// copied from and to: what [`Noise::render_volume_into`](crate::Noise::render_volume_into)
    /// writes.
    pub fn create_volume_texture(
        &self,
        label: &str,
        (width, height, depth): (u32, u32, u32),
    ) -> Result<wgpu::Texture> {
        let max = self.device.limits().max_texture_dimension_3d;
        if [width, height, depth].iter().any(|&n| n == 0 || n > max) {
            return Err(ProgramError::InvalidVolume {
                width,
                height,
                depth,
                max,
            }
            .into());
        }
        self.scoped("create_volume_texture", || {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: depth,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D3,
                format: FORMAT,
                usage: wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            })
        })
    }

    /// As [`Context::create_texture`], of another colour format.
    pub fn create_texture_as(
        &self,
        label: &str,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
    ) -> Result<wgpu::Texture> {
        self.check_size(width, height)?;
        self.scoped("create_texture", || {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent(width, height),
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            })
        })
    }

    /// Writes RGBA8 texels (`4 * width * height` bytes, rows top to bottom) into a
    /// texture of that size; into an `Rgba16Float` or `Rgba32Float` texture as the
    /// values `c / 255`.
    pub fn upload(&self, texture: &wgpu::Texture, rgba: &[u8]) -> Result<()> {
        use wgpu::TextureFormat as F;
        let formats = [FORMAT, F::Rgba16Float, F::Rgba32Float];
        if !formats.contains(&texture.format())
            || texture.dimension() != wgpu::TextureDimension::D2
            || texture.depth_or_array_layers() != 1
        {
            return Err(GpuError::UploadTexture {
                what: format!(
                    "{:?} {:?} of {} layers",
                    texture.dimension(),
                    texture.format(),
                    texture.depth_or_array_layers()
                ),
            }
            .into());
        }
        let (width, height) = (texture.width(), texture.height());
        check_data_len("upload", rgba.len(), width, height, TEXEL_BYTES as usize)?;
        let converted: Vec<u8>;
        let (data, texel) = match texture.format() {
            wgpu::TextureFormat::Rgba32Float => {
                converted = rgba
                    .iter()
                    .flat_map(|&c| (f32::from(c) / 255.0).to_le_bytes())
                    .collect();
                (&converted[..], 16)
            }
            wgpu::TextureFormat::Rgba16Float => {
                converted = rgba
                    .iter()
                    .flat_map(|&c| f16_bits(f32::from(c) / 255.0).to_le_bytes())
                    .collect();
                (&converted[..], 8)
            }
            _ => (rgba, TEXEL_BYTES),
        };
        self.scoped("upload", || {
            self.queue.write_texture(
                texture.as_image_copy(),
                data,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(width * texel),
                    rows_per_image: Some(height),
                },
                extent(width, height),
            );
        })
    }

    /// Waits until all submitted work has finished, at most the context's timeout
    /// ([`Context::with_timeout`]): [`GpuError::Timeout`] after it.
    pub fn wait(&self) -> Result<()> {
        self.check_device()?;
        let _turn = self.turn()?;
        let wait = wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(self.timeout),
        };
        match self.device.poll(wait) {
            Ok(_) => Ok(()),
            Err(wgpu::PollError::Timeout) => Err(GpuError::Timeout {
                seconds: self.timeout.as_secs_f64(),
            }
            .into()),
            Err(source) => Err(GpuError::Wait { source }.into()),
        }
    }

    /// Reads a texture back: its texels (4 bytes each for [`FORMAT`]), rows top to
    /// bottom (and a 3D texture's slices front to back, each drawn into a 2D texture
    /// first: wgpu's OpenGL backend copies only slice 0 out of a 3D texture), with the
    /// 256-byte row alignment of the copy removed. A texture larger
    /// than the device's `max_buffer_size` is read in bands of rows, each through a
    /// staging buffer the device allows.
    pub fn read_texture(&self, texture: &wgpu::Texture) -> Result<Vec<u8>> {
        if texture.dimension() != wgpu::TextureDimension::D3 {
            return self.read_2d(texture);
        }
        let (width, height) = (texture.width(), texture.height());
        let depth = texture.depth_or_array_layers();
        // The whole readback's size, checked and reserved before any layer is read.
        let bytes = readback_bytes(texture.size(), texture.format())?;
        let mut out = Vec::new();
        out.try_reserve_exact(bytes as usize)
            .map_err(|_| ProgramError::OutOfMemory { bytes })?;
        let layer =
            self.create_texture_as("mpnoise volume layer", width, height, texture.format())?;
        let draw = self.layer_draw(texture, &layer)?;
        for z in 0..depth {
            self.draw_layer(&draw, z)?;
            out.extend(self.read_2d(&layer)?);
        }
        Ok(out)
    }

    /// What draws the layers of `volume` 1:1 into the 2D `target` of its size, made
    /// once per readback: the pipeline, the layer index's buffer, the bind group and
    /// the target's view.
    fn layer_draw(&self, volume: &wgpu::Texture, target: &wgpu::Texture) -> Result<LayerDraw> {
        let label = Some("mpnoise volume layer");
        self.scoped("making the volume layer pipeline", || {
            let device = &self.device;
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label,
                source: wgpu::ShaderSource::Wgsl(
                    super::shaders::module_source(super::shaders::VOLUME).into(),
                ),
            });
            let target_state = wgpu::ColorTargetState {
                format: target.format(),
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            };
            let pipeline = super::shaders::fullscreen_pipeline(
                device,
                "mpnoise volume layer",
                None,
                &module,
                "fs_layer",
                target_state,
            );
            let index = device.create_buffer(&wgpu::BufferDescriptor {
                label,
                size: 16,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let view = volume.create_view(&wgpu::TextureViewDescriptor {
                label,
                ..Default::default()
            });
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label,
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::TextureView(&view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: index.as_entire_binding(),
                    },
                ],
            });
            let target_view = target.create_view(&wgpu::TextureViewDescriptor {
                label,
                ..Default::default()
            });
            LayerDraw {
                pipeline,
                index,
                bind,
                target_view,
            }
        })
    }

    /// Layer `z` drawn by `draw` (each layer's draw is read back before the next
    /// writes the index).
    fn draw_layer(&self, draw: &LayerDraw, z: u32) -> Result<()> {
        let label = Some("mpnoise volume layer");
        self.scoped("reading a volume's layer", || {
            self.queue
                .write_buffer(&draw.index, 0, bytemuck::cast_slice(&[z, 0u32, 0, 0]));
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label });
            {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label,
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &draw.target_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&draw.pipeline);
                pass.set_bind_group(0, &draw.bind, &[]);
                pass.draw(0..3, 0..1);
            }
            self.queue.submit([encoder.finish()]);
        })
    }

    /// [`Context::read_texture`] of a 2D texture.
    fn read_2d(&self, texture: &wgpu::Texture) -> Result<Vec<u8>> {
        let (width, height) = (texture.width(), texture.height());
        let texel = texture
            .format()
            .block_copy_size(None)
            .unwrap_or(TEXEL_BYTES);
        let row = width * texel;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let max = self.device.limits().max_buffer_size;
        let band = u32::try_from(max / u64::from(padded))
            .unwrap_or(u32::MAX)
            .clamp(1, height.max(1));
        if u64::from(padded) > max {
            return Err(GpuError::RowTooLarge {
                row_bytes: padded,
                max,
            }
            .into());
        }
        let bytes = u64::from(row) * u64::from(height);
        let mut out = Vec::new();
        out.try_reserve_exact(usize::try_from(bytes).unwrap_or(usize::MAX))
            .map_err(|_| ProgramError::OutOfMemory { bytes })?;
        let mut y = 0;
        while y < height {
            let rows = band.min(height - y);
            self.read_band(texture, (y, rows), (row, padded), &mut out)?;
            y += rows;
        }
        Ok(out)
    }

    /// Rows `y .. y + rows` of `texture` appended to `out`.
    fn read_band(
        &self,
        texture: &wgpu::Texture,
        (y, rows): (u32, u32),
        (row, padded): (u32, u32),
        out: &mut Vec<u8>,
    ) -> Result<()> {
        let size = u64::from(padded) * u64::from(rows);
        let kept = self
            .readback
            .lock()
            .map_or(None, |mut k| k.take())
            .filter(|b| b.size() == size);
        let (tx, rx) = std::sync::mpsc::channel();
        let buffer = self.scoped("readback", || {
            let buffer = kept.unwrap_or_else(|| {
                self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("mpnoise readback"),
                    size,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                })
            });
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("mpnoise readback encoder"),
                });
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y, z: 0 },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(rows),
                    },
                },
                extent(texture.width(), rows),
            );
            self.queue.submit([encoder.finish()]);
            buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                // The receiver lives until the wait below returns.
                let _ = tx.send(r);
            });
            buffer
        })?;
        self.wait()?;
        let readback =
            |e: Box<dyn std::error::Error + Send + Sync>| GpuError::Readback { source: e };
        rx.recv_timeout(self.timeout)
            .map_err(|e| readback(e.into()))?
            .map_err(|e| readback(e.into()))?;
        self.scoped("readback unmap", || -> Result<()> {
            {
                let mapped = buffer
                    .slice(..)
                    .get_mapped_range()
                    .map_err(|e| readback(e.into()))?;
                for r in 0..rows as usize {
                    let start = r * padded as usize;
                    out.extend_from_slice(&mapped[start..start + row as usize]);
                }
            }
            buffer.unmap();
            Ok(())
        })??;
        if let Ok(mut k) = self.readback.lock() {
            *k = Some(buffer);
        }
        Ok(())
    }

    /// The first error on the crate's own device that no error scope caught, raised
    /// on the calling thread (wgpu reports an error on the thread whose call caused
    /// it); that thread's others are cleared, and other threads' errors are left for
    /// them. At most [`UNCAPTURED_KEPT`] are kept, the oldest dropped first. Always
    /// `None` on a shared device, whose uncaptured errors go to the application's
    /// handler.
    pub fn take_uncaptured(&self) -> Option<wgpu::Error> {
        let sink = self.uncaptured.as_ref()?;
        let mut v = sink
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let me = std::thread::current().id();
        let first = v.iter().position(|(t, _)| *t == me).map(|i| v.remove(i).1);
        v.retain(|(t, _)| *t != me);
        first
    }

    /// Runs `f` inside validation and out-of-memory error scopes and returns the first
    /// error they caught, instead of letting wgpu print it or panic.
    ///
    /// It checks the device first ([`Context::check_device`]): a lost device is
    /// [`GpuError::DeviceLost`] before anything is recorded.
    pub fn scoped<T>(&self, during: &'static str, f: impl FnOnce() -> T) -> Result<T> {
        self.check_device()?;
        let _turn = self.turn()?;
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let value = f();
        let errors = [block_on(validation.pop()), block_on(oom.pop())];
        if let Some(e) = errors.into_iter().flatten().next() {
            return Err(gpu_error(during, e));
        }
        if let Some(source) = self.take_uncaptured() {
            return Err(GpuError::Wgpu {
                kind: "uncaptured",
                during,
                source,
            }
            .into());
        }
        Ok(value)
    }
}

fn gpu_error(during: &'static str, e: wgpu::Error) -> Error {
    let kind = match e {
        wgpu::Error::OutOfMemory { .. } => "out-of-memory",
        wgpu::Error::Validation { .. } => "validation",
        _ => "internal",
    };
    GpuError::Wgpu {
        kind,
        during,
        source: e,
    }
    .into()
}

/// The IEEE half-precision bits nearest to `v` (ties to even), for `v` in
/// [0, 65504]; the crate only converts values in [0, 1].
pub(crate) fn f16_bits(v: f32) -> u16 {
    if v == 0.0 {
        return 0;
    }
    let bits = v.to_bits();
    let exp = ((bits >> 23) & 0xff) as i32 - 127 + 15;
    let mant = bits & 0x7f_ffff;
    if exp <= 0 {
        // Subnormal: 2^-24 steps.
        let q = v / 2f32.powi(-24);
        return q.round_ties_even() as u16;
    }
    // Round the 23-bit mantissa to 10 bits, ties to even; a carry moves the exponent.
    let half = (exp as u32) << 10 | mant >> 13;
    let rest = mant & 0x1fff;
    let up = rest > 0x1000 || (rest == 0x1000 && half & 1 == 1);
    (half + u32::from(up)) as u16
}

/// The value of IEEE half-precision bits.
pub fn f16_value(h: u16) -> f32 {
    let exp = i32::from(h >> 10 & 0x1f);
    let mant = f32::from(h & 0x3ff);
    let sign = if h >> 15 == 1 { -1.0 } else { 1.0 };
    sign * match exp {
        0 => mant * 2f32.powi(-24),
        31 => f32::INFINITY,
        e => (1.0 + mant / 1024.0) * 2f32.powi(e - 15),
    }
}

/// A 2D extent of one layer.
pub(crate) fn extent(width: u32, height: u32) -> wgpu::Extent3d {
    wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: 1,
    }
}

/// Blocks on a wgpu future (they resolve on `poll`, or at once on native backends).
pub(crate) fn block_on<F: Future>(f: F) -> F::Output {
    pollster::block_on(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A volume's readback is sized before anything is allocated: within the limit it
    /// is its bytes, past it (or past `u64`) a typed error.
    #[test]
    fn a_readback_past_the_byte_limit_is_refused_before_it_allocates() {
        let size = |width, height, depth_or_array_layers| wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers,
        };
        let rgba32 = wgpu::TextureFormat::Rgba32Float;
        assert_eq!(
            readback_bytes(size(64, 64, 16), FORMAT).unwrap(),
            64 * 64 * 16 * 4
        );
        assert_eq!(
            readback_bytes(size(64, 64, 16), rgba32).unwrap(),
            64 * 64 * 16 * 16
        );
        for (s, f) in [
            (size(2048, 2048, 1024), FORMAT),
            (size(2048, 2048, 512), rgba32),
            (size(u32::MAX, u32::MAX, u32::MAX), rgba32),
        ] {
            assert!(matches!(
                readback_bytes(s, f),
                Err(Error::Program(ProgramError::OutOfMemory { .. }))
            ));
        }
    }
}
