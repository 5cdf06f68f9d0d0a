//! The crate's typed errors. Every message says what to do about it.

/// Anything that can go wrong in `mpnoise`: an error of one of the crate's layers.
/// Match on the layer, then on its variant (`Error::Program(ProgramError::InvalidSplit
/// { .. })`); every layer's error converts into it with `?`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A program, its options, inputs or sizes ([`ProgramError`]).
    #[error(transparent)]
    Program(#[from] ProgramError),
    /// The GPU ([`GpuError`]).
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A mesh or scene ([`SceneError`]).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// An output file ([`IoError`]).
    #[error(transparent)]
    Io(#[from] IoError),
}

/// A program, its options or its inputs are not valid, or a reference was asked outside
/// its domain: found before any work starts (the programs-as-data layer and the
/// references).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProgramError {
    /// A fixed-point split outside `b_f` in `0..=8`.
    #[error("invalid fixed-point split: {frac_bits} fraction bits of 8; choose frac_bits in 0..=8 (b_i = 8 - b_f)")]
    InvalidSplit {
        /// The rejected number of fraction bits.
        frac_bits: u32,
    },
    /// An octave count outside 1 to 8.
    #[error(
        "{count} octaves: choose 1 to {max} (at octave {max} every 8-bit code has shifted out)"
    )]
    InvalidOctaves {
        /// The rejected count.
        count: u32,
        /// The most octaves.
        max: u32,
    },
    /// A spectral exponent that is negative or not finite.
    #[error("beta {value} is not a finite number >= 0; pass the exponent of 1/f^beta, 1 for 1/f")]
    InvalidBeta {
        /// The rejected exponent.
        value: f64,
    },
    /// Packed 16.8 accumulation where 8-bit blends would read the packed bytes.
    #[error("{what} cannot take packed 16.8 luminance: its 8-bit blends would split the packed bytes; use the rgba8 format, or one octave")]
    PackedUnsupported {
        /// What was asked for.
        what: &'static str,
    },
    /// The exclusive-or hash asked of a program whose arithmetic has no exclusive-or.
    #[error("the {method} program has no exclusive-or: the general program adds its three components in one register-combiner dot product, and the combiner program randomizes bit by bit in the combiners; use the sum hash, or the sgi or plane program")]
    XorHashUnsupported {
        /// The program.
        method: &'static str,
    },
    /// What is written for the cube's three axes, asked of the 2D program.
    #[error("{what} is written for three axes (the cube's eight corners); the plane program has two: use the rgba8 format")]
    ThreeAxesOnly {
        /// What was asked for.
        what: &'static str,
    },
    /// A pass program asked of a reference method.
    #[error(
        "{method} is a reference, not a pass program; use the sgi, general or combiner method"
    )]
    NotAProgram {
        /// The method asked for.
        method: &'static str,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("{what} {value} is not finite; pass a finite number")]
    NonFinite {
        /// What the number is (`solid coordinate`, `PixelTransfer scale or bias`).
        what: &'static str,
        /// The rejected number.
        value: f64,
    },
    /// A noise that has no function of one point ([`Noise::sampler`](crate::Noise::sampler),
    /// [`Noise::wgsl`](crate::Noise::wgsl)).
    #[error("{what} has no point function: {why}")]
    NoPointFunction {
        /// What was asked for.
        what: String,
        /// Why, and what to do instead.
        why: &'static str,
    },
    /// A point coordinate past the range in which an f32 holds every lattice code.
    #[error("point coordinate {value} is too large: |p| 2^{frac_bits} must be under 2^24, where an f32 still holds every lattice code; pass integer codes to sample_code, or wrap p by the period {period} first")]
    PointTooLarge {
        /// The rejected coordinate.
        value: f32,
        /// The fraction bits.
        frac_bits: u32,
        /// The lattice's period in coordinate units, `2^b_i`.
        period: f64,
    },
    /// A point outside the domain on which a reference's arithmetic is defined.
    #[error("{what} is defined for coordinates in [{min}, {max}], got {value}; bring the point into that range (the lattice repeats every 4096 cells)")]
    OutOfDomain {
        /// The function.
        what: &'static str,
        /// The rejected coordinate.
        value: f64,
        /// The smallest coordinate.
        min: f64,
        /// The largest coordinate.
        max: f64,
    },
    /// A solid coordinate outside what the 8-bit fixed-point format can hold.
    #[error("solid coordinate {value} is outside [0, {max}] for {frac_bits} fraction bits; use encode_wrapping to wrap it, or fewer fraction bits")]
    CoordinateOutOfRange {
        /// The rejected coordinate.
        value: f64,
        /// The largest representable coordinate, `255 / 2^b_f`.
        max: f64,
        /// The format's fraction bits.
        frac_bits: u32,
    },
    /// A solid coordinate too large for its code to be known exactly: beyond
    /// `2^(53 - b_f)` an f64 no longer holds the integer `floor(s * 2^b_f)`, so the
    /// 8-bit code it wraps to would be arbitrary.
    #[error("solid coordinate {value} is too large to wrap exactly at {frac_bits} fraction bits: |s| must be below {limit}; subtract a multiple of the lattice period {period} first")]
    CoordinateTooLarge {
        /// The rejected coordinate.
        value: f64,
        /// The bound on `|s|`, `2^(53 - b_f)`.
        limit: f64,
        /// The format's fraction bits.
        frac_bits: u32,
        /// The period of the codes, `2^b_i` (256 codes).
        period: f64,
    },
    /// A program's PixelTransfer with a NaN or infinite scale or bias.
    #[error(
        "op {op} has a PixelTransfer {what} of {value}, which is not finite; pass finite numbers"
    )]
    NonFiniteTransfer {
        /// The index of the op.
        op: usize,
        /// `scale` or `bias`.
        what: &'static str,
        /// The rejected number.
        value: f32,
    },
    /// A program with more textures, tables, setups or ops than the crate takes.
    #[error("the program has {count} {what}; at most {max} are allowed: split the program, or share its textures and tables")]
    TooMany {
        /// What there are too many of.
        what: &'static str,
        /// How many the program has.
        count: usize,
        /// The most allowed.
        max: usize,
    },
    /// A program over a framebuffer with no texels.
    #[error("a program of size {width}x{height} has no texels; give both sides at least 1")]
    EmptySize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// A texture or image size that is zero or above what the device allows.
    #[error("size {width}x{height} is invalid: each side must be in 1..={max}")]
    InvalidSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// The largest side the device (or format) allows.
        max: u32,
    },
    /// A volume whose side is zero or above what the device allows, or with no slice.
    #[error("volume {width}x{height}x{depth} is invalid: each side must be in 1..={max}")]
    InvalidVolume {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Requested depth (slices).
        depth: u32,
        /// The largest side allowed.
        max: u32,
    },
    /// A buffer of texel data whose length does not match the image size.
    #[error("{what} holds {got} elements but {width}x{height} needs {expected}; pass one element per channel of every texel")]
    DataLength {
        /// What the data was for.
        what: &'static str,
        /// Elements given.
        got: usize,
        /// Elements needed.
        expected: usize,
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// Two textures that an operation needs to be the same size are not.
    #[error("texture sizes differ: {a_width}x{a_height} vs {b_width}x{b_height}; use textures of one size")]
    SizeMismatch {
        /// First texture width.
        a_width: u32,
        /// First texture height.
        a_height: u32,
        /// Second texture width.
        b_width: u32,
        /// Second texture height.
        b_height: u32,
    },
    /// Host memory for a machine's textures could not be allocated.
    #[error("could not allocate {bytes} bytes for the program's textures; use a smaller size")]
    OutOfMemory {
        /// The bytes asked for.
        bytes: u64,
    },
    /// A program draws from a texture that is neither an input nor saved before.
    #[error("the program reads texture {name:?} (op {op}) before anything is saved into it; savetex it first or declare it as an input")]
    UnsavedTexture {
        /// The texture's name.
        name: String,
        /// The index of the op that reads it.
        op: usize,
    },
    /// A program refers to a texture or lookup table it does not declare.
    #[error("op {op} refers to {what} {index}, which the program does not declare; create it with the program's builder")]
    UnknownId {
        /// `texture` or `lookup table`.
        what: &'static str,
        /// The id's index.
        index: usize,
        /// The index of the op.
        op: usize,
    },
    /// A read of a texture the program run last does not declare.
    #[error("texture {index} is not one of the {textures} textures of the program run last; read a texture it declares")]
    UnknownTarget {
        /// The id's index.
        index: usize,
        /// How many textures the program declares.
        textures: usize,
    },
    /// A read of a texture a fused machine did not compute.
    #[error("{target} is not an output of the fused program; declare it with Program::output before the run, or read it on a multipass machine")]
    NotAnOutput {
        /// What was asked for.
        target: String,
    },
    /// A program too large to fuse on this adapter.
    #[error("the program is too large to fuse on this adapter: {what}; run it on a multipass machine or split it")]
    FusedTooLarge {
        /// What exceeds which limit.
        what: String,
    },
    /// Fused32 asked of a method it does not cover.
    #[error("Fused32 computes the SGI, general and combiner programs' algorithm; {method} has none: run it fused in 8 bits or multipass")]
    NoFused32 {
        /// The method's name.
        method: &'static str,
    },
    /// An exclusive-or blend on a draw that is not a plain texture draw.
    #[error("op {op} blends with Xor through a transfer, a PixelMap or the combiners; Xor blends only plain draws: draw through them and save first, then blendtex the result with Xor")]
    XorDraw {
        /// The op's index.
        op: usize,
    },
    /// A named point of a program that it does not have.
    #[error("the program has no mark {name:?}; use one of: {known}")]
    UnknownMark {
        /// The rejected name.
        name: String,
        /// The marks it has, comma separated.
        known: String,
    },
    /// A channel index other than 0 (R) to 3 (A).
    #[error("channel {channel} does not exist; an RGBA image has channels 0 (R) to 3 (A)")]
    Channel {
        /// The rejected index.
        channel: usize,
    },
    /// Two sequences compared pairwise have different lengths.
    #[error("{what}: {a} values against {b}; compare sequences of one length")]
    LengthMismatch {
        /// What was compared.
        what: &'static str,
        /// The first length.
        a: usize,
        /// The second length.
        b: usize,
    },
    /// A rule set name that is not known.
    #[error("unknown rule set {name:?}; choose one of: {known}")]
    UnknownRules {
        /// The rejected name.
        name: String,
        /// The known names, comma separated.
        known: String,
    },
    /// A PixelMap lookup table that does not have one entry per byte.
    #[error(
        "a PixelMap table has {got} entries; it needs exactly 256 (one output byte per input byte)"
    )]
    MapLength {
        /// The rejected length.
        got: usize,
    },
    /// A run given the wrong number of input images.
    #[error("the program takes {expected} input images ({names}) but was given {got}")]
    InputCount {
        /// How many inputs the program declares.
        expected: usize,
        /// How many were given.
        got: usize,
        /// The inputs' names.
        names: String,
    },
    /// A machine was asked to read back before running a program.
    #[error("nothing to read: run a program on this machine first")]
    NotRun,
    /// A register-combiner setup with too many or too few general stages.
    #[error("a register-combiner pass has {stages} general stages; use 1 to {max} (2 per pass on the GeForce2, 8 on the GeForce3)")]
    CombinerStages {
        /// The stages given.
        stages: usize,
        /// The most allowed.
        max: usize,
    },
    /// A register-combiner setup the extension rejects (INVALID_OPERATION).
    #[error("register combiner stage {stage}, {portion} portion: {what}")]
    InvalidCombiner {
        /// The stage (the stage count for the final combiner).
        stage: usize,
        /// "RGB", "alpha" or "final".
        portion: &'static str,
        /// What is wrong and what to do.
        what: String,
    },
    /// A split the register-combiner program cannot use.
    #[error("the register-combiner program needs integer and fraction bits: {frac_bits} fraction bits of 8 leaves none of one; choose frac_bits in 1..=7")]
    CombinerSplit {
        /// The fraction bits asked for.
        frac_bits: u32,
    },
}

/// The GPU: adapters and devices, wgpu's own errors (kept as the source), waits and
/// readbacks, the application's textures.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GpuError {
    /// A texture [`Noise::render_into`](crate::Noise::render_into) cannot write.
    #[error("cannot render noise into a {format} texture with usage {usage}: make a {dimension} Rgba8Unorm texture of one sample with COPY_DST usage, and render 8-bit framebuffers into it")]
    TargetTexture {
        /// What the call writes: a `2D` texture (a slice, an atlas) or a `3D` one (a
        /// volume).
        dimension: &'static str,
        /// The texture's format (or what the settings would write).
        format: String,
        /// The texture's usage.
        usage: String,
    },
    /// A texture [`Context::upload`](crate::gpu::Context::upload) cannot fill.
    #[error("cannot upload RGBA bytes into a {what} texture: upload into a 2D texture of one layer, Rgba8Unorm (or the Rgba16Float and Rgba32Float the precision sweep uses)")]
    UploadTexture {
        /// The texture's dimension, layers and format.
        what: String,
    },
    /// No graphics adapter could be found.
    #[error("no GPU adapter found ({0}); install a Vulkan driver (e.g. Mesa's lavapipe: apt-get install mesa-vulkan-drivers libvulkan1) or use the soft machine")]
    NoAdapter(String),
    #[cfg(feature = "gpu")]
    /// The adapter refused to create a device.
    #[error("could not create a GPU device on {adapter}: {source}; check the driver, or use the soft machine")]
    RequestDevice {
        /// The adapter.
        adapter: String,
        /// wgpu's error.
        #[source]
        source: wgpu::RequestDeviceError,
    },
    #[cfg(feature = "gpu")]
    /// A wgpu validation, out-of-memory or internal error captured in an error scope,
    /// or one that escaped every scope on the crate's own device.
    #[error("GPU {kind} error in {during}: {source}")]
    Wgpu {
        /// `validation`, `out-of-memory`, `internal` or `uncaptured`.
        kind: &'static str,
        /// What the crate was doing.
        during: &'static str,
        /// wgpu's error.
        #[source]
        source: wgpu::Error,
    },
    #[cfg(feature = "gpu")]
    /// Waiting for submitted GPU work failed.
    #[error(
        "waiting for the GPU failed: {source}; the device may have been lost, create a new Context"
    )]
    Wait {
        /// wgpu's error.
        #[source]
        source: wgpu::PollError,
    },
    /// The GPU did not finish in the context's timeout.
    #[error("the GPU did not finish within {seconds} s; the device may be hung: create a new Context, or give a longer timeout (Context::with_timeout)")]
    Timeout {
        /// The timeout.
        seconds: f64,
    },
    /// The device is lost (destroyed, reset or removed).
    #[error("the GPU device of {adapter} is lost ({why}); create a new Context (and its machines) on a working device")]
    DeviceLost {
        /// The adapter.
        adapter: String,
        /// What showed it.
        why: String,
    },
    /// Reading a texture back to the host failed.
    #[error(
        "reading back a texture failed: {source}; the device may have been lost, create a new Context"
    )]
    Readback {
        /// Why: wgpu's mapping error, or the map callback that never came.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A GPU backend asked of a runner made without a GPU.
    #[error("the {backend} backend runs on a GPU: make its runner with a Context (Runner::gpu), or pick a CPU backend")]
    NeedsGpu {
        /// The backend's name.
        backend: String,
    },
    /// A CPU twin of an adapter whose probe matched no rule set.
    #[error("the 8-bit rules of {adapter} are not known (its probe matched no rule set); name a rule set for the CPU machines")]
    RulesUnknown {
        /// The adapter.
        adapter: String,
    },
    /// One row of a texture is larger than the device's largest buffer.
    #[error("one row of {row_bytes} bytes exceeds the device's max_buffer_size of {max}; read a narrower texture")]
    RowTooLarge {
        /// The row's padded bytes.
        row_bytes: u32,
        /// The device's limit.
        max: u64,
    },
    /// Generated WGSL that naga rejected (a bug in the code generator: report it with
    /// the program).
    #[error("the fused shader does not validate at line {line} ({text:?}): {message}; run the program on a multipass machine instead")]
    FusedShader {
        /// The line, from 1 (0 where naga gave no place).
        line: usize,
        /// The line's text.
        text: String,
        /// naga's message.
        message: String,
    },
    /// A device feature a setting needs and the adapter lacks.
    #[error("{what} needs the wgpu feature {feature}, which {adapter} does not have; choose another format or adapter")]
    MissingFeature {
        /// The feature.
        feature: &'static str,
        /// What needs it.
        what: &'static str,
        /// The adapter.
        adapter: String,
    },
    /// An adapter whose probe found no complete rule set (a part that neither matched
    /// a candidate nor could be measured), so no soft machine is its exact twin.
    #[error("the probe of adapter {adapter} found no complete rule set ({differences}); run the fused machine under a named rule set (`Noise::rules`, `FusedGpu::with_rules`), whose bytes do not depend on the adapter's arithmetic")]
    UnmatchedRules {
        /// The adapter.
        adapter: String,
        /// What differed.
        differences: String,
    },
    /// A rule set named for the multipass GPU machine that is not the adapter's own.
    #[error("the multipass GPU machine computes adapter {adapter}'s own rules ({probed}), not {named}; run the fused machine (`Noise::fused(true)`), which computes any rule set on any adapter")]
    MultipassRules {
        /// The adapter.
        adapter: String,
        /// Its probed rules.
        probed: String,
        /// The rules named.
        named: String,
    },
    /// The fused GPU machine on an adapter whose reads or stores of exact bytes are
    /// not exact, so that its integer arithmetic would not give the CPU's bytes.
    #[error("adapter {adapter} does not read or store every byte exactly ({why}); the fused GPU machine needs both: run on the CPU (`Noise::render`)")]
    InexactBytes {
        /// The adapter.
        adapter: String,
        /// What was not exact.
        why: String,
    },
    /// A multipass 8-bit run on an adapter whose bytes no soft twin vouches for.
    #[error("adapter {adapter} has no soft twin ({differences}), so the multipass machine's bytes would be unverified; use the fused machine (`Noise::fused(true)`), which gives the CPU's bytes on any adapter, optionally under a named rule set (`Noise::rules`), or opt in to unverified bytes (`GpuOptions::unverified`, `Noise::unverified(true)`)")]
    Unverified {
        /// The adapter.
        adapter: String,
        /// What differed.
        differences: String,
    },
    /// No adapter of that name.
    #[error("no GPU adapter matches {wanted:?}; the adapters are: {available}")]
    UnknownAdapter {
        /// The name asked for (a part of `backend: name`).
        wanted: String,
        /// The adapters there are.
        available: String,
    },
    /// The adapter reads a pipeline's second texture through the first one's binding.
    #[error("adapter {adapter} reads a second texture through the first one's binding, so register-combiner passes with two textures would be wrong; on Mesa's OpenGL 3.3 drivers (softpipe) set MESA_EXTENSION_OVERRIDE=-GL_ARB_compute_shader, or use another adapter")]
    SecondTexture {
        /// The adapter.
        adapter: String,
    },
}

/// A mesh, its atlas or a scene's settings.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// A built-in mesh too coarse to be a surface.
    #[error("a mesh of {rings} rings and {segments} segments is too coarse; use at least {min_rings} rings and {min_segments} segments")]
    MeshResolution {
        /// Rings asked for.
        rings: u32,
        /// Segments asked for.
        segments: u32,
        /// The fewest rings.
        min_rings: u32,
        /// The fewest segments.
        min_segments: u32,
    },
    /// Torus radii that make no torus.
    #[error("a torus needs radii major > minor > 0; got major {major} and minor {minor}")]
    TorusRadii {
        /// The centre circle's radius.
        major: f32,
        /// The tube's radius.
        minor: f32,
    },
    /// An OBJ file that could not be read as a mesh.
    #[error("cannot read the OBJ mesh {path}: {message}; give a Wavefront OBJ file with at least one face")]
    Obj {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// A mesh with no triangles.
    #[error("the mesh has no triangles; give it at least one")]
    EmptyMesh,
    /// A triangle that names a vertex the mesh does not have.
    #[error("triangle {triangle} names vertex {index} but the mesh has {vertices}; fix the mesh's indices")]
    MeshIndex {
        /// The triangle.
        triangle: usize,
        /// The index.
        index: u32,
        /// Vertices of the mesh.
        vertices: usize,
    },
    /// An atlas cell too small to hold a chart and its margin.
    #[error(
        "an atlas cell of {cell} texels cannot hold a triangle and its margin; use at least {min}"
    )]
    AtlasCell {
        /// The cell side asked for.
        cell: u32,
        /// The smallest.
        min: u32,
    },
    /// Lattice cells across a mesh that its 8-bit codes cannot hold.
    #[error("{cells} lattice cells across the mesh do not fit 8-bit codes at {frac_bits} fraction bits; use a positive number up to {max}")]
    SceneCells {
        /// Cells asked for.
        cells: f64,
        /// The most.
        max: f64,
        /// The split's fraction bits.
        frac_bits: u32,
    },
    /// An atlas pruned to no texels.
    #[error("no texel is covered, so there is nothing to compute; cover at least one texel")]
    EmptyCoverage,
}

/// Writing an output file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// Writing an output file failed.
    #[error("could not write {path}: {message}; check that the folder exists and is writable")]
    Write {
        /// The file being written.
        path: String,
        /// Why.
        message: String,
    },
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// An [`ProgramError::DataLength`] unless `got` is `per_texel` elements for each of the
/// `width * height` texels.
pub(crate) fn check_data_len(
    what: &'static str,
    got: usize,
    width: u32,
    height: u32,
    per_texel: usize,
) -> Result<()> {
    // Checked: a size whose product overflows can match no buffer.
    let expected = (width as usize)
        .checked_mul(height as usize)
        .and_then(|n| n.checked_mul(per_texel));
    let expected = expected.unwrap_or(usize::MAX);
    if got != expected || expected == usize::MAX {
        return Err(ProgramError::DataLength {
            what,
            got,
            expected,
            width,
            height,
        }
        .into());
    }
    Ok(())
}
