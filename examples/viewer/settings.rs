//! The viewer's settings: what the controls set, kept between runs as JSON, and the
//! [`Noise`] they describe.

use clap::ValueEnum;
use mpnoise::lattice::{Hash, Interp, Sum};
use mpnoise::rules::Rules;
use mpnoise::slice::Method;
use mpnoise::{FixedPoint, Noise};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A pass program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ValueEnum)]
pub enum MethodSel {
    Sgi,
    General,
    Combiner,
    Plane,
}

impl MethodSel {
    pub const ALL: [Self; 4] = [Self::Sgi, Self::General, Self::Combiner, Self::Plane];

    pub fn method(self) -> Method {
        match self {
            Self::Sgi => Method::Sgi,
            Self::General => Method::General,
            Self::Combiner => Method::Combiner,
            Self::Plane => Method::Plane,
        }
    }
}

/// Where the program runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ValueEnum)]
pub enum BackendSel {
    /// `GpuMachine`: every pass a render pass, every save a texture copy.
    MultipassGpu,
    /// `FusedGpu`: the whole program per texel in one shader, the same bytes.
    FusedGpu,
    /// `SoftMachine`: the CPU's multipass reference.
    Soft,
    /// `FusedMachine`: the fused program on every CPU thread.
    FusedCpu,
}

impl BackendSel {
    pub const ALL: [Self; 4] = [
        Self::MultipassGpu,
        Self::FusedGpu,
        Self::Soft,
        Self::FusedCpu,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Self::MultipassGpu => "multipass GPU",
            Self::FusedGpu => "fused8 GPU",
            Self::Soft => "soft (CPU multipass)",
            Self::FusedCpu => "fused8 CPU",
        }
    }

    pub fn fused(self) -> bool {
        matches!(self, Self::FusedGpu | Self::FusedCpu)
    }

    pub fn gpu(self) -> bool {
        matches!(self, Self::MultipassGpu | Self::FusedGpu)
    }
}

/// The central panel's tab.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ValueEnum)]
pub enum Tab {
    Noise,
    Passes,
    Scene,
}

/// What of a texture the scrubber shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ValueEnum)]
pub enum Channel {
    Rgb,
    R,
    G,
    B,
    A,
}

impl Channel {
    pub const ALL: [Self; 5] = [Self::Rgb, Self::R, Self::G, Self::B, Self::A];

    /// The texel as shown: the colour, or one channel as grey.
    pub fn show(self, t: [u8; 4]) -> [u8; 4] {
        let grey = |v: u8| [v, v, v, 255];
        match self {
            Self::Rgb => [t[0], t[1], t[2], 255],
            Self::R => grey(t[0]),
            Self::G => grey(t[1]),
            Self::B => grey(t[2]),
            Self::A => grey(t[3]),
        }
    }
}

/// The scene tab's mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ValueEnum)]
pub enum MeshSel {
    Sphere,
    Torus,
}

/// Everything the controls set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    pub method: MethodSel,
    pub backend: BackendSel,
    /// The CPU machines' rule set (`Rules::known` names), or `probed`: the adapter's.
    pub rules: String,
    pub frac_bits: u32,
    pub r: f64,
    /// How fast play moves `r`, in lattice units per second.
    pub speed: f64,
    pub size: u32,
    pub octaves: u32,
    pub beta: f64,
    pub turbulence: bool,
    pub cubic: bool,
    pub xor: bool,
    /// General combiner stages per pass (2 or 8).
    pub stages: usize,
    pub prune: bool,
    pub band_limit: bool,
    pub zoom: u32,
    pub tab: Tab,
    /// The scrubber: the framebuffer and textures after this many ops.
    pub pass: usize,
    /// The scrubber's texture: `framebuffer` or a texture's name.
    pub texture: String,
    pub channel: Channel,
    pub mesh: MeshSel,
    pub playing: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: MethodSel::Sgi,
            backend: BackendSel::FusedGpu,
            rules: "probed".into(),
            frac_bits: 4,
            r: 0.5,
            speed: 0.5,
            size: 256,
            octaves: 1,
            beta: 1.0,
            turbulence: false,
            cubic: false,
            xor: false,
            stages: 2,
            prune: true,
            band_limit: false,
            zoom: 1,
            tab: Tab::Noise,
            pass: 0,
            texture: FRAMEBUFFER.into(),
            channel: Channel::Rgb,
            mesh: MeshSel::Sphere,
            playing: false,
        }
    }
}

/// The largest `|r|` the viewer takes (a lattice code of `r 2^b_f` stays far within
/// `f64`'s integers).
pub const R_LIMIT: f64 = 1e6;

/// The fastest play, in lattice units per second (the speed slider's end).
pub const MAX_SPEED: f64 = 4.0;

/// The scrubber's name for the framebuffer.
pub const FRAMEBUFFER: &str = "framebuffer";

/// The sizes offered.
pub const SIZES: [u32; 5] = [64, 128, 256, 512, 1024];

impl Settings {
    /// The noise these settings describe (checked when it is planned).
    pub fn noise(&self) -> Result<Noise, String> {
        let split = FixedPoint::new(self.frac_bits).map_err(|e| e.to_string())?;
        Ok(Noise::of_method(self.method.method())
            .split(split)
            .interp(if self.cubic {
                Interp::Cubic
            } else {
                Interp::Linear
            })
            .octaves(self.octaves)
            .beta(self.beta)
            .sum(if self.turbulence {
                Sum::Turbulence
            } else {
                Sum::Fbm
            })
            .hash(if self.xor { Hash::Xor } else { Hash::Sum })
            .stages(self.stages)
            .fused(self.backend.fused())
            .prune(self.prune)
            .band_limit(self.band_limit))
    }

    /// The CPU machines' rules: the named set, or `probed` (the adapter's, where
    /// known).
    pub fn cpu_rules(&self, probed: Option<Rules>) -> Result<Rules, String> {
        match self.rules.as_str() {
            "probed" => probed.ok_or_else(|| {
                "the adapter's rules are not known: choose a named rule set".to_owned()
            }),
            name => Rules::named(name).map_err(|e| e.to_string()),
        }
    }

    /// What a render depends on: the settings but the view's.
    pub fn render_key(&self) -> Settings {
        Settings {
            zoom: 1,
            tab: Tab::Noise,
            pass: 0,
            texture: String::new(),
            channel: Channel::Rgb,
            mesh: MeshSel::Sphere,
            playing: false,
            speed: 0.0,
            ..self.clone()
        }
    }

    /// Checks every value against the bounds the flags take (so a saved file is held
    /// to them as the flags are): what is wrong, in one line.
    pub fn validate(&self) -> Result<(), String> {
        let within =
            |name: &str, v: f64, lo: f64, hi: f64| match v.is_finite() && (lo..=hi).contains(&v) {
                true => Ok(()),
                false => Err(format!("{name} {v} is not within {lo} to {hi}")),
            };
        within("frac_bits", f64::from(self.frac_bits), 0.0, 8.0)?;
        within("size", f64::from(self.size), 16.0, 1024.0)?;
        within("octaves", f64::from(self.octaves), 1.0, 8.0)?;
        within("zoom", f64::from(self.zoom), 1.0, 16.0)?;
        within("stages", self.stages as f64, 1.0, 8.0)?;
        within("beta", self.beta, 0.0, 1e6)?;
        within("r", self.r, -R_LIMIT, R_LIMIT)?;
        within("speed", self.speed, 0.0, MAX_SPEED)?;
        if !(self.rules == "probed" || Rules::named(&self.rules).is_ok()) {
            return Err(format!(
                "rules {}: not probed, lavapipe, softpipe, exact or half-up",
                self.rules
            ));
        }
        Ok(())
    }

    /// The settings saved at `path`: `Ok(None)` where there are none; what is wrong
    /// where the file does not read, does not parse, holds a value the viewer does not
    /// know, or one out of its bounds ([`Settings::validate`]).
    pub fn load(path: &Path) -> Result<Option<Settings>, String> {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e.to_string()),
        };
        let s: Settings = serde_json::from_slice(&bytes).map_err(|e| e.to_string())?;
        s.validate()?;
        Ok(Some(s))
    }

    /// [`Settings::load`], the defaults where the file is wrong: it is kept as
    /// `PATH.bad` (so the exit's save loses nothing) and one line on stderr says so.
    pub fn load_or_defaults(path: &Path) -> Settings {
        match Self::load(path) {
            Ok(s) => s.unwrap_or_default(),
            Err(why) => {
                let mut bad = path.as_os_str().to_owned();
                bad.push(".bad");
                let kept = match std::fs::copy(path, &bad) {
                    Ok(_) => format!("kept as {}", Path::new(&bad).display()),
                    Err(e) => format!("not kept ({e})"),
                };
                eprintln!(
                    "viewer: the settings in {} are not used ({why}); {kept}; starting from the defaults",
                    path.display()
                );
                Settings::default()
            }
        }
    }

    /// Saves the settings at `path`: a temporary file renamed over it.
    pub fn save(&self, path: &Path) -> Result<(), String> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        }
        let json = serde_json::to_vec_pretty(self).map_err(|e| e.to_string())?;
        mpnoise::io::write_atomic(path, |out| out.write_all(&json)).map_err(|e| e.to_string())
    }
}

/// Where the settings live between runs: `$XDG_CONFIG_HOME/mpnoise/viewer.json`, or
/// under `~/.config`.
pub fn default_path() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("mpnoise").join("viewer.json"))
}
