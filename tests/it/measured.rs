//! Rules measured where no named set fits: the probe's analysis fed what hypothetical
//! adapters answer (an fp16 blender, a store rounding half up at some boundaries, a
//! modulate off the nearest byte on a few pairs, draws wider than 8 bits within a
//! pass, and adapters whose answers are no function of the bytes), each twin held to
//! an evaluation of the hypothetical rule written here; and on both software
//! adapters, rules built from the measurements alone (the candidates ignored) give
//! the named sets' bytes.

use crate::common;
use mpnoise::gpu::{probe_target, FusedGpu, Probe, ProbeTarget};
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::{Blend, ColorMask, Image, Op, PixelMap, Program, Transfer};
use mpnoise::rules::{Modulate, Read, Round, Rules, Store};

/// `v` rounded to the nearest fp16 value (ties to even), as an `f32`.
fn f16_nearest(v: f32) -> f32 {
    let a = v.abs();
    if a < 2f32.powi(-14) {
        let q = 2f32.powi(-24);
        return ((a / q).round_ties_even() * q).copysign(v);
    }
    let b = v.to_bits();
    let lsb = (b >> 13) & 1;
    f32::from_bits((b + 0x0FFF + lsb) & !0x1FFF)
}

fn nearest(s: u8, d: u8) -> u8 {
    (f64::from(s) * f64::from(d) / 255.0).round() as u8
}

fn half_even(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round_ties_even() as u8
}

/// A hypothetical adapter, stated as plain functions of bytes and values.
#[derive(Clone, Copy)]
struct Hypo {
    read: fn(u8) -> f32,
    store: fn(f32) -> u8,
    index: fn(f32) -> u8,
    modulate: fn(u8, u8) -> u8,
    inverse: fn(u8, u8) -> u8,
    /// 8 bits between draws in one render pass.
    merge: bool,
    /// Called on each answer: where the adapter is no function of its inputs.
    calls: u32,
    noise: Noise,
}

/// How a hypothetical adapter fails to be a function of its inputs.
#[derive(Clone, Copy, PartialEq)]
enum Noise {
    None,
    /// The second run of the blends gives other bytes.
    SecondRunDiffers,
    /// A modulate's result depends on the channel it is drawn in.
    ChannelDependent,
}

fn exact_read(c: u8) -> f32 {
    (f64::from(c) / 255.0) as f32
}

impl Hypo {
    const EXACT: Hypo = Hypo {
        read: exact_read,
        store: half_even,
        index: half_even,
        modulate: nearest,
        inverse: |s, d| nearest(255 - s, d),
        merge: true,
        calls: 0,
        noise: Noise::None,
    };

    fn transfer(&self, c: u8, t: &Transfer, ch: usize) -> f32 {
        (self.read)(c) * t.scale[ch] + t.bias[ch]
    }

    fn blend(&self, b: Blend, s: u8, d: u8) -> u8 {
        match b {
            Blend::Replace => s,
            Blend::Add => s.saturating_add(d),
            Blend::Subtract => s.saturating_sub(d),
            Blend::ReverseSubtract => d.saturating_sub(s),
            Blend::Modulate => (self.modulate)(s, d),
            Blend::ModulateInverse => (self.inverse)(s, d),
            Blend::Xor => s ^ d,
        }
    }
}

fn map_bytes(img: &Image, f: impl Fn(usize, u8) -> u8) -> Image {
    let rgba = img
        .rgba()
        .iter()
        .enumerate()
        .map(|(i, &c)| f(i % 4, c))
        .collect();
    Image::new(img.width(), img.height(), rgba).unwrap()
}

impl ProbeTarget for Hypo {
    fn adapter(&self) -> (String, String) {
        ("hypothetical".into(), "test".into())
    }
    fn read_bits(&mut self, row: &Image) -> mpnoise::Result<Vec<u32>> {
        Ok(row
            .rgba()
            .iter()
            .map(|&c| (self.read)(c).to_bits())
            .collect())
    }
    fn store(&mut self, values: &[f32]) -> mpnoise::Result<Vec<u8>> {
        Ok(values.iter().map(|&v| (self.store)(v)).collect())
    }
    fn map_index(&mut self, values: &[f32]) -> mpnoise::Result<Vec<u8>> {
        Ok(values.iter().map(|&v| (self.index)(v)).collect())
    }
    fn transfers(
        &mut self,
        row: &Image,
        transfers: &[Transfer],
        map: Option<&PixelMap>,
    ) -> mpnoise::Result<Vec<Image>> {
        Ok(transfers
            .iter()
            .map(|t| {
                map_bytes(row, |ch, c| {
                    let v = self.transfer(c, t, ch);
                    match map {
                        Some(m) => m.table(ch)[usize::from((self.index)(v))],
                        None => (self.store)(v),
                    }
                })
            })
            .collect())
    }
    fn blends(
        &mut self,
        src: &Image,
        dst: &Image,
        blends: &[Blend],
    ) -> mpnoise::Result<Vec<Image>> {
        self.calls += 1;
        let second = self.calls > 1 && self.noise == Noise::SecondRunDiffers;
        Ok(blends
            .iter()
            .map(|&b| {
                let rgba = src
                    .rgba()
                    .iter()
                    .zip(dst.rgba())
                    .enumerate()
                    .map(|(i, (&s, &d))| {
                        let v = self.blend(b, s, d);
                        let odd = (i % 4 == 2 && self.noise == Noise::ChannelDependent)
                            || (second && i == 4 * 1000);
                        match (odd, b) {
                            (true, Blend::Modulate) if v > 0 && s == 7 => v - 1,
                            (true, Blend::Modulate) if second => v ^ 1,
                            _ => v,
                        }
                    })
                    .collect();
                Image::new(src.width(), src.height(), rgba).unwrap()
            })
            .collect())
    }
    fn modulate_chain(&mut self, row: &Image, under: u8, apart: bool) -> mpnoise::Result<Image> {
        Ok(map_bytes(row, |_, c| match apart || self.merge {
            true => (self.modulate)(c, (self.modulate)(c, under)),
            // Wider than 8 bits between the draws: the products in f32, stored once.
            false => (self.store)((self.read)(c) * (self.read)(c) * (self.read)(under)),
        }))
    }
    fn blend_over(
        &mut self,
        row: &Image,
        (t, b): (Transfer, Blend),
        under: [u8; 4],
        _apart: bool,
    ) -> mpnoise::Result<Image> {
        Ok(map_bytes(row, |ch, c| {
            self.blend(b, (self.store)(self.transfer(c, &t, ch)), under[ch])
        }))
    }
    fn clears(&mut self, colors: &[[u8; 4]]) -> mpnoise::Result<Vec<[u8; 4]>> {
        Ok(colors.to_vec())
    }
    fn second_texture(&mut self) -> mpnoise::Result<bool> {
        Ok(true)
    }
}

/// The bytes of a one-op program on `m`: `src` blended by `blend` onto `dst`.
fn blended(m: &mut dyn Machine, (src, dst): (&Image, &Image), blend: Blend) -> Vec<u8> {
    let p = mpnoise::gpu::blends_program(src.width(), src.height(), &[blend]);
    m.run(&p, &[src, dst]).unwrap();
    m.read(Target::Texture(p.outputs()[0])).unwrap().into_rgba()
}

/// The bytes of `row` through `transfer` (and `map`) on `m`.
fn transferred(m: &mut dyn Machine, row: &Image, t: Transfer, map: Option<PixelMap>) -> Vec<u8> {
    let mut p = Program::new(row.width(), row.height());
    let s = p.input("src");
    let map = map.map(|m| p.map(m));
    let out = p.texture("out");
    p.push(Op::Draw {
        src: s,
        transfer: t,
        map,
        blend: Blend::Replace,
        mask: ColorMask::ALL,
    });
    p.push(Op::Save { dst: out });
    p.output(out);
    m.run(&p, &[row]).unwrap();
    m.read(Target::Texture(out)).unwrap().into_rgba()
}

fn row() -> Image {
    Image::new(
        256,
        1,
        (0..1024).map(|i| (i / 4 + 61 * (i % 4)) as u8).collect(),
    )
    .unwrap()
}

/// Both twins of `rules` (the soft machine, and the fused CPU machine), and the fused
/// GPU machine on every adapter, against `hypo` evaluated directly: every blend of
/// every byte pair, transfers that land on and beside ties, and a lookup.
fn assert_twins_are(hypo: &Hypo, rules: Rules, what: &str) {
    let (src, dst) = common::byte_pairs();
    let mut machines: Vec<(String, Box<dyn Machine>)> = vec![
        ("soft".into(), Box::new(SoftMachine::with_rules(rules))),
        (
            "fused8 cpu".into(),
            Box::new(FusedMachine::with_rules(rules)),
        ),
    ];
    for ctx in common::gpus() {
        machines.push((
            format!("fused8 gpu on {}", common::name(&ctx)),
            Box::new(FusedGpu::checked(&ctx, rules).unwrap()),
        ));
    }
    let transfers = [
        Transfer::uniform(0.5, 0.0),
        Transfer::uniform(1.0 / 16.0, -0.5 / 255.0),
        Transfer::uniform(0.7, 0.001),
        Transfer::uniform(1.5, -0.25),
    ];
    let map =
        PixelMap::luminance(&(0..=255u8).map(|i| i.wrapping_mul(7)).collect::<Vec<_>>()).unwrap();
    let row = row();
    for (name, m) in &mut machines {
        // Every blend's form on every machine (the fused GPU machine's WGSL among
        // them) on all 65 536 pairs.
        for b in Blend::ALL.into_iter().chain([Blend::Xor]) {
            let got = blended(m.as_mut(), (&src, &dst), b);
            let want: Vec<u8> = src
                .rgba()
                .iter()
                .zip(dst.rgba())
                .map(|(&s, &d)| hypo.blend(b, s, d))
                .collect();
            let i = got.iter().zip(&want).position(|(a, b)| a != b);
            assert!(i.is_none(), "{what}: {name}: {b:?} differs at {i:?}");
        }
        for t in transfers {
            for map in [None, Some(map.clone())] {
                let got = transferred(m.as_mut(), &row, t, map.clone());
                let want: Vec<u8> = row
                    .rgba()
                    .iter()
                    .enumerate()
                    .map(|(i, &c)| {
                        let v = hypo.transfer(c, &t, i % 4);
                        match &map {
                            Some(m) => m.table(i % 4)[usize::from((hypo.index)(v))],
                            None => (hypo.store)(v),
                        }
                    })
                    .collect();
                let i = got.iter().zip(&want).position(|(a, b)| a != b);
                assert!(
                    i.is_none(),
                    "{what}: {name}: {t:?} (map {}) differs at {i:?}",
                    map.is_some()
                );
            }
        }
    }
}

fn measured(probe: &Probe) -> Vec<&'static str> {
    probe.measured_parts()
}

#[test]
fn an_fp16_blender_is_measured_and_its_twins_blend_as_it_does() {
    fn f16_product(s: u8, d: u8) -> u8 {
        let (a, b) = (
            f16_nearest(f32::from(s) / 255.0),
            f16_nearest(f32::from(d) / 255.0),
        );
        half_even(f16_nearest(a * b))
    }
    fn f16_inverse(s: u8, d: u8) -> u8 {
        let a = f16_nearest(1.0 - f16_nearest(f32::from(s) / 255.0));
        half_even(f16_nearest(a * f16_nearest(f32::from(d) / 255.0)))
    }
    let hypo = Hypo {
        modulate: f16_product,
        inverse: f16_inverse,
        ..Hypo::EXACT
    };
    // The hypothesis has teeth: fp16 products are not the nearest bytes everywhere.
    let off = (0..=255u8)
        .flat_map(|s| (0..=255u8).map(move |d| (s, d)))
        .filter(|&(s, d)| f16_product(s, d) != nearest(s, d))
        .count();
    assert!(off > 100, "{off}");
    let probe = probe_target(&mut hypo.clone(), true).unwrap();
    assert_eq!(measured(&probe), ["modulate"], "{}", probe.summary());
    let rules = probe.rules().unwrap();
    assert!(matches!(rules.modulate, Modulate::Measured(_)));
    assert_eq!((rules.read, rules.store), (Read::Exact, Store::HalfEven));
    assert!(rules.is_measured() && rules.known_name().is_none());
    assert_twins_are(&hypo, rules, "fp16 blender");
}

#[test]
fn a_store_rounding_half_up_at_some_boundaries_is_measured_exactly() {
    fn store(v: f32) -> u8 {
        let x = v.clamp(0.0, 1.0) * 255.0;
        let k = x.floor();
        match x - k == 0.5 && (k as u32).is_multiple_of(3) {
            true => k as u8 + 1,
            false => x.round_ties_even() as u8,
        }
    }
    let hypo = Hypo {
        store,
        ..Hypo::EXACT
    };
    let probe = probe_target(&mut hypo.clone(), true).unwrap();
    assert_eq!(measured(&probe), ["store"], "{}", probe.summary());
    let rules = probe.rules().unwrap();
    // Every value that can be stored, on and beside every tie, and a sweep.
    let mut values: Vec<f32> = (0..=1f32.to_bits())
        .step_by(7919)
        .map(f32::from_bits)
        .collect();
    for k in 0..255u16 {
        let tie = (f32::from(k) + 0.5) / 255.0;
        values.extend([tie.next_down(), tie, tie.next_up()]);
        let x = f32::from(k) + 0.5;
        values.extend([x / 255.0, (x / 255.0).next_up(), (x / 255.0).next_down()]);
    }
    values.extend([-1.0, 2.0, f32::NAN.abs(), -0.0]);
    for v in values.iter().filter(|v| !v.is_nan()) {
        assert_eq!(rules.store(*v), store(*v), "{v:e}");
    }
    assert_twins_are(&hypo, rules, "store half up at some boundaries");
}

#[test]
fn a_modulate_off_the_nearest_byte_on_a_few_pairs_is_measured() {
    const ODD: [(u8, u8); 4] = [(3, 200), (77, 91), (254, 128), (200, 200)];
    fn product(s: u8, d: u8) -> u8 {
        nearest(s, d) - u8::from(ODD.contains(&(s, d)))
    }
    fn inverse(s: u8, d: u8) -> u8 {
        nearest(255 - s, d) - u8::from((s, d) == (100, 100))
    }
    let hypo = Hypo {
        modulate: product,
        inverse,
        ..Hypo::EXACT
    };
    let probe = probe_target(&mut hypo.clone(), true).unwrap();
    assert_eq!(measured(&probe), ["modulate"], "{}", probe.summary());
    let rules = probe.rules().unwrap();
    for s in 0..=255u8 {
        for d in 0..=255u8 {
            assert_eq!(rules.blend(Blend::Modulate, s, d), product(s, d));
            assert_eq!(rules.blend(Blend::ModulateInverse, s, d), inverse(s, d));
        }
    }
    assert_twins_are(&hypo, rules, "modulate off on a few pairs");
}

#[test]
fn draws_wider_than_8_bits_in_a_pass_are_found_and_the_twin_rounds_between_passes() {
    let hypo = Hypo {
        merge: false,
        ..Hypo::EXACT
    };
    let probe = probe_target(&mut hypo.clone(), true).unwrap();
    let rules = probe.rules().unwrap();
    assert!(
        !rules.merge_draws && measured(&probe).is_empty(),
        "{}",
        probe.summary()
    );
    assert_eq!(
        rules,
        Rules {
            merge_draws: false,
            ..Rules::EXACT
        }
    );
    // The twin rounds every draw, as the adapter does with a pass per draw.
    let row = row();
    let p = mpnoise::gpu::modulate_chain(256, 1, 215);
    let mut soft = SoftMachine::with_rules(rules);
    soft.run(&p, &[&row]).unwrap();
    let got = soft.read(Target::Framebuffer).unwrap().into_rgba();
    let want = hypo
        .clone()
        .modulate_chain(&row, 215, true)
        .unwrap()
        .into_rgba();
    assert_eq!(got, want);
    assert_twins_are(&hypo, rules, "wider passes");
}

#[test]
fn an_adapter_whose_answers_are_no_function_of_the_bytes_has_no_rules() {
    for noise in [Noise::SecondRunDiffers, Noise::ChannelDependent] {
        let hypo = Hypo {
            modulate: |s, d| nearest(s, d) ^ u8::from(s == 9 && d == 9),
            noise,
            ..Hypo::EXACT
        };
        let probe = probe_target(&mut hypo.clone(), true).unwrap();
        assert!(probe.rules.is_none(), "{}", probe.summary());
        let e = probe.rules().unwrap_err().to_string();
        assert!(e.contains("modulate: not a function of its inputs"), "{e}");
        // A part that matched stays matched.
        assert!(probe
            .parts
            .iter()
            .any(|p| p.name == "store" && p.rule == "half-even"));
    }
}

#[test]
fn with_the_candidates_ignored_every_measurable_part_is_measured_and_gives_the_same_rules() {
    for (name, hypo) in [("exact", Hypo::EXACT)] {
        let probe = probe_target(&mut hypo.clone(), false).unwrap();
        assert_eq!(
            measured(&probe),
            ["read", "store", "map index", "modulate"],
            "{name}"
        );
        let rules = probe.rules().unwrap();
        assert!(matches!(rules.map_index, Round::Measured(_)));
        for c in 0..=255u8 {
            assert_eq!(rules.read(c).to_bits(), Rules::EXACT.read(c).to_bits());
        }
        assert_twins_are(&hypo, rules, "measured exact");
    }
}

/// The programs of `common::cases` at 16x16, a few splits, and their inputs.
fn some_cases() -> Vec<common::Case> {
    let keep = ["b_f=0 ", "b_f=4 ", "b_f=7 "];
    common::cases(16, 16, 137)
        .into_iter()
        .filter(|c| keep.iter().any(|k| c.name.contains(k)))
        .collect()
}

#[test]
fn on_each_adapter_the_measured_rules_give_the_named_sets_bytes() {
    use proptest::strategy::{Strategy, ValueTree};
    for ctx in common::gpus() {
        let name = common::name(&ctx);
        let named = ctx.probe().unwrap().rules().unwrap();
        let probe = ctx.probe_measured().unwrap();
        assert_eq!(
            measured(&probe),
            ["read", "store", "map index", "modulate"],
            "{name}: {}",
            probe.summary()
        );
        let rules = probe.rules().unwrap();
        assert_ne!(rules, named);
        assert_eq!(
            (rules.fused, rules.blend_source, rules.merge_draws),
            (named.fused, named.blend_source, named.merge_draws)
        );
        let mut gpu = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
        for case in some_cases() {
            let refs: Vec<&Image> = case.inputs.iter().collect();
            let out = Target::Texture(case.program.outputs()[0]);
            let bytes = |m: &mut dyn Machine| {
                m.run(&case.program, &refs).unwrap();
                m.read(out).unwrap().into_rgba()
            };
            let want = bytes(&mut SoftMachine::with_rules(named));
            assert_eq!(
                bytes(&mut SoftMachine::with_rules(rules)),
                want,
                "{name}: soft: {}",
                case.name
            );
            assert_eq!(
                bytes(&mut FusedMachine::with_rules(rules)),
                want,
                "{name}: fused: {}",
                case.name
            );
            assert_eq!(bytes(&mut gpu), want, "{name}: multipass: {}", case.name);
        }
        // The fuzzer's generated programs.
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        let strategy = crate::trust::gen::spec(12, 10);
        for k in 0..60 {
            let spec = strategy.new_tree(&mut runner).unwrap().current();
            let (p, inputs) = crate::trust::gen::build(&spec);
            let refs: Vec<&Image> = inputs.iter().collect();
            let targets: Vec<Target> = (0..p.textures().len())
                .map(|i| Target::Texture(mpnoise::pass::TexId(i as u16)))
                .chain([Target::Framebuffer])
                .collect();
            let bytes = |rules| {
                let mut m = SoftMachine::with_rules(rules);
                m.run(&p, &refs).unwrap();
                targets
                    .iter()
                    .flat_map(|&t| m.read(t).unwrap().into_rgba())
                    .collect::<Vec<u8>>()
            };
            assert_eq!(
                bytes(rules),
                bytes(named),
                "{name}: generated {k}\n{}",
                p.listing()
            );
        }
    }
}
