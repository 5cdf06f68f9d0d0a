//! What the probe found on an adapter, as data: [`Probe`], and the [`Facts`] a
//! [`GpuMachine`](super::GpuMachine) takes from it. Below the context, the machine
//! and the probe, which all use it.

use crate::rules::Rules;

/// What [`Context::probe`](crate::gpu::Context::probe) measured on an adapter.
///
/// [`Context::probe`](crate::gpu::Context::probe): an adapter's 8-bit rules, measured with small probe programs.
///
/// Each part measures one rule, with what the parts before it found:
/// 1. **read**: every byte read by `shaders/probe.wgsl`'s `fs_read`, which writes the
///    f32 it saw bit for bit into an `Rgba32Uint` target (no arithmetic);
/// 2. **store**: chosen f32 values output by `fs_store` into an `Rgba8Unorm` target:
///    every exact byte value, every tie `(k + 1/2) / 255` and the f32 values either
///    side of it, and values 0.02 to 0.3 LSB above and below each tie (a store
///    through fp16 rounding toward zero moves those just above a tie below it);
/// 3. **fused**: the machine's own transfer pipeline on 32 (byte, scale, bias) cases
///    built so that `read(c) * scale + bias` stores a different byte fused than
///    unfused, with every other byte of the draws compared as well;
/// 4. **map index**: the machine's lookup pipeline through an identity table, with
///    transfers that put values on exact ties;
/// 5. **blends**: add, subtract, reverse subtract, modulate and modulate by `1 - src`
///    on all 65 536 byte pairs;
/// 6. **draws in one pass**: every byte modulated twice onto 215 in one render pass
///    (where the framebuffer is wider than 8 bits within a pass the products are not
///    rounded in between), then with a pass per draw, which must round;
/// 7. **blend source**: transfers whose results fall between bytes, blended by each
///    blend (each draw in its own pass where draws cannot share one): whether the
///    blend unit combines the stored byte or the f32 output;
/// 8. **clear**: 32 clear values, 0, 1, 127, 128, 254 and 255 among them.
///
/// A part matches the candidates (the variants of [`Read`](crate::rules::Read),
/// [`Store`](crate::rules::Store), [`Round`](crate::rules::Round),
/// [`Modulate`](crate::rules::Modulate), fused or not) that agree with every case; the first that does is
/// taken. Where none does, a part with a measured form keeps what it measured as the
/// rule ([`crate::rules::measured`]): the read as the value of each byte; the store and
/// the map index as the least value of each byte, bisected on the adapter (about 30
/// draws of the 255 boundaries each) and checked against the chosen values; the
/// modulate and its inverse as their tables of all 65 536 pairs. Each measurement is
/// taken twice (the modulates the second time in another program), and each byte pair
/// is drawn in four channels at four texels: where the results differ, the part is not
/// a function of its inputs, and the probe lists the cases. The other parts (fusion,
/// add and subtract, draws in one pass, blend source, clears) have candidates only.
/// Where a part has no rule, the probe says what differs and gives no rules.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    /// The adapter's name.
    pub adapter: String,
    /// Its backend.
    pub backend: String,
    /// The rules, when every part matched a candidate.
    pub rules: Option<Rules>,
    /// Each part of the probe.
    pub parts: Vec<ProbePart>,
    /// What matched no candidate, one line per part (empty when `rules` is some).
    pub differences: Vec<String>,
    /// Whether a pipeline reads its second texture through its own binding (the
    /// register combiners' texture 1). Mesa's OpenGL 3.3 drivers with compute shaders
    /// do not, through wgpu 30: it takes the binding layout as written in the shader,
    /// which GLSL 3.30 cannot say, so every texture reads unit 0.
    pub second_texture: bool,
    /// Where a byte does not read as a value that rounds back to it (`round(255 x)`),
    /// or a value `n / 255` does not store as `n`: the cases, at most a few. Empty on
    /// every adapter the crate knows; the fused GPU machine needs it empty.
    pub inexact_bytes: Vec<String>,
    /// How long the probe took, pipelines included, in milliseconds.
    pub millis: f64,
}

/// One part of a probe.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProbePart {
    /// What it measures (`read`, `store`, `fused`, `map index`, `add and subtract`,
    /// `modulate`, `clear`).
    pub name: &'static str,
    /// The values compared.
    pub cases: usize,
    /// The candidates that agree with every case.
    pub matched: Vec<&'static str>,
    /// The rule taken: the first candidate that matched, `measured`, or `none`.
    pub rule: &'static str,
    /// Whether the rule was measured (no candidate matched, or candidates were off).
    pub measured: bool,
}

impl Probe {
    /// The rules, or [`GpuError::UnmatchedRules`](crate::GpuError::UnmatchedRules)
    /// with what differed where the probe found none.
    pub fn rules(&self) -> crate::Result<Rules> {
        self.rules.ok_or_else(|| {
            crate::GpuError::UnmatchedRules {
                adapter: self.adapter.clone(),
                differences: self.differences.join("; "),
            }
            .into()
        })
    }

    /// The parts whose rule was measured, by name.
    pub fn measured_parts(&self) -> Vec<&'static str> {
        self.parts
            .iter()
            .filter(|p| p.measured)
            .map(|p| p.name)
            .collect()
    }

    /// The name of the known rule set the adapter follows, if any.
    pub fn known(&self) -> Option<&'static str> {
        self.rules.and_then(|r| r.known_name())
    }

    /// The rules in words: the known set's name and what it does, the parts of a set
    /// no known one has, or what the probe could not settle.
    pub fn rules_described(&self) -> String {
        match (self.known(), &self.rules) {
            (Some(name), Some(r)) => format!("`{name}`: {}", r.describe()),
            (None, Some(r)) => format!("no known set: {}", r.describe()),
            (_, None) => format!("incomplete: {}", self.differences.join("; ")),
        }
    }

    /// One line: the adapter, the rule set (or what differs) and the cost.
    pub fn summary(&self) -> String {
        let cases: usize = self.parts.iter().map(|p| p.cases).sum();
        let rules = match (&self.rules, self.known()) {
            (Some(_), Some(name)) => format!("rules {name}"),
            (Some(r), None) => format!(
                "rules of no known set: {} (measured: {})",
                r.describe(),
                self.measured_parts().join(", ")
            ),
            (None, _) => format!("no complete rule set: {}", self.differences.join("; ")),
        };
        let second = if self.second_texture {
            ""
        } else {
            "; reads a second texture through the first's binding"
        };
        format!(
            "{} ({}): {rules}{second}; {cases} values probed in {:.1} ms",
            self.adapter, self.backend, self.millis
        )
    }
}

/// What a [`GpuMachine`](super::GpuMachine) needs to know of its adapter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Facts {
    /// Whether draws may share a render pass ([`Rules::merge_draws`]).
    pub merge_draws: bool,
    /// Whether a pipeline reads a second texture through its own binding.
    pub second_texture: bool,
}

impl Probe {
    /// The facts a machine takes: merged draws where the rules allow them (or where
    /// no rule set matched, as before any was known).
    pub(crate) fn facts(&self) -> Facts {
        Facts {
            merge_draws: self.rules.is_none_or(|r| r.merge_draws),
            second_texture: self.second_texture,
        }
    }
}
