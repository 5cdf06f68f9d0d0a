//! An interactive viewer of the paper's programs, in a real window (eframe, egui,
//! wgpu): drag `r`, change the split, octaves, method or backend and see the noise at
//! once; step through the passes; turn Figure 13's sphere.
//!
//! ```text
//! cargo run --release --example viewer [-- --method sgi --backend fused-gpu --r 0.5 ...]
//! ```
//!
//! The noise runs through the crate's application path: `Context::from_device` on
//! eframe's device and queue, `Noise::render_into_on` with a machine kept between
//! frames, into a texture egui shows (no readback; the error figure reads the noise
//! back at most every 0.4 s). Settings are kept in `$XDG_CONFIG_HOME/mpnoise/viewer.json`
//! (or `--settings PATH`); flags override them. `--screenshot PATH --frames N`
//! captures the window after N frames into PATH (PNG) and PATH with `.json` (where each
//! image lies in it), then closes. Keys: space play, left/right step a pass
//! (page up/down ten), + and - zoom, 1 2 3 the tabs. Where no window can be made it
//! says so in one line and exits with status 1.

#[path = "../common/flags.rs"]
mod flags;

mod app;
mod passes;
mod render;
mod scene;
mod settings;

use clap::Parser;
use eframe::egui;
use flags::{HashArg, InterpArg, OnOff, SumArg};
use settings::{BackendSel, Channel, MeshSel, MethodSel, Settings, Tab};
use std::path::PathBuf;
use std::process::ExitCode;

/// The viewer; every setting flag overrides the saved settings.
#[derive(Debug, Parser)]
#[command(name = "viewer")]
struct Args {
    #[arg(long, value_enum)]
    method: Option<MethodSel>,
    #[arg(long, value_enum)]
    backend: Option<BackendSel>,
    /// The CPU machines' rule set (lavapipe, softpipe, exact, half-up) or probed.
    #[arg(long)]
    rules: Option<String>,
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=8))]
    frac_bits: Option<u32>,
    #[arg(long, allow_negative_numbers = true)]
    r: Option<f64>,
    #[arg(long, value_parser = clap::value_parser!(u32).range(16..=1024))]
    size: Option<u32>,
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=8))]
    octaves: Option<u32>,
    #[arg(long)]
    beta: Option<f64>,
    #[arg(long, value_enum)]
    sum: Option<SumArg>,
    #[arg(long, value_enum)]
    interp: Option<InterpArg>,
    #[arg(long, value_enum)]
    hash: Option<HashArg>,
    #[arg(long)]
    stages: Option<usize>,
    #[arg(long, value_enum)]
    prune: Option<OnOff>,
    #[arg(long, value_enum)]
    band_limit: Option<OnOff>,
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16))]
    zoom: Option<u32>,
    #[arg(long, value_enum)]
    tab: Option<Tab>,
    /// The scrubber's pass (ops run).
    #[arg(long)]
    pass: Option<usize>,
    /// The scrubber's texture: framebuffer or a texture's name.
    #[arg(long)]
    texture: Option<String>,
    #[arg(long, value_enum)]
    channel: Option<Channel>,
    #[arg(long, value_enum)]
    mesh: Option<MeshSel>,
    /// Start playing (r moves).
    #[arg(long)]
    play: bool,
    /// Capture the window into this PNG after `--frames` frames, then close.
    #[arg(long)]
    screenshot: Option<PathBuf>,
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=10000))]
    frames: u32,
    /// Where the settings are kept (a screenshot run keeps none unless given).
    #[arg(long)]
    settings: Option<PathBuf>,
    /// The window's inner size, in points.
    #[arg(long, default_value_t = 1280.0)]
    width: f32,
    #[arg(long, default_value_t = 860.0)]
    height: f32,
}

impl Args {
    /// The saved settings with the flags given applied.
    fn settings(&self, saved: Settings) -> Result<Settings, String> {
        let mut s = saved;
        macro_rules! set {
            ($($field:ident),*) => { $(if let Some(v) = self.$field.clone() { s.$field = v; })* };
        }
        set!(
            method, backend, rules, frac_bits, r, size, octaves, beta, stages, zoom, tab, pass,
            texture, channel, mesh
        );
        if let Some(v) = self.sum {
            s.turbulence = v == SumArg::Turbulence;
        }
        if let Some(v) = self.interp {
            s.cubic = v == InterpArg::Cubic;
        }
        if let Some(v) = self.hash {
            s.xor = v == HashArg::Xor;
        }
        if let Some(v) = self.prune {
            s.prune = v.on();
        }
        if let Some(v) = self.band_limit {
            s.band_limit = v.on();
        }
        s.playing |= self.play;
        s.validate().map_err(|e| format!("--{e}"))?;
        Ok(s)
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let path = match (&args.settings, &args.screenshot) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(_)) => None,
        (None, None) => settings::default_path(),
    };
    let saved = path
        .as_deref()
        .map(Settings::load_or_defaults)
        .unwrap_or_default();
    let s = match args.settings(saved) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("viewer: {e}");
            return ExitCode::from(2);
        }
    };
    let outcome = app::Outcome::default();
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([args.width, args.height])
            .with_title("mpnoise viewer"),
        // The texels egui shows are the noise's bytes: no dithering.
        dithering: false,
        wgpu_options: eframe::egui_wgpu::WgpuConfiguration {
            surface: eframe::egui_wgpu::SurfaceConfig {
                present_mode: wgpu::PresentMode::AutoNoVsync,
                desired_maximum_frame_latency: Some(2),
            },
            ..Default::default()
        },
        ..Default::default()
    };
    let shot = args.screenshot.clone().map(|p| (p, args.frames));
    let result = eframe::run_native(
        "mpnoise viewer",
        options,
        Box::new({
            let outcome = outcome.clone();
            move |cc| Ok(Box::new(app::App::new(cc, s, path, shot, outcome)?))
        }),
    );
    if let Err(e) = result {
        eprintln!("viewer: no window could be made ({e}); run it in a desktop session or under `xvfb-run -a`");
        return ExitCode::from(1);
    }
    match outcome.failure() {
        Some(e) => {
            eprintln!("viewer: {e}");
            ExitCode::from(1)
        }
        None => ExitCode::SUCCESS,
    }
}
