//! The BERT encoder of all-MiniLM-L6-v2, run forward in f32 on the CPU: the
//! computation of Hugging Face's `BertModel` (and candle's) — token,
//! position and type embeddings with LayerNorm, then per layer a masked
//! multi-head self-attention, its output projection, residual + LayerNorm,
//! the exact-erf GELU feed-forward, residual + LayerNorm.
//!
//! Laid out for short inputs on few cores, which is what a query is (about
//! 24 tokens): the three attention projections are one product (Q, K, V
//! side by side), each product is split by output columns into one
//! single-threaded gemm call per rayon worker (no hand-offs inside a
//! product, each worker reads only its half of the weights), the bias is the
//! product's starting value and GELU runs on each worker's own columns.
//!
//! It owns the weights, in the `(in, out)` row-major layout its products read,
//! and the forward pass. It must not tokenize, pool, find model files or
//! print (that is `embed` and `model`).

use candle_core::safetensors::MmapedSafetensors;
use candle_core::DType;
use rayon::prelude::*;
use serde::Deserialize;

/// LayerNorm parameters of one normalisation.
struct Norm {
    gamma: Vec<f32>,
    beta: Vec<f32>,
}

/// A dense layer `y = x W + b`, `W` stored `(inputs, outputs)` row-major.
struct Linear {
    weight: Vec<f32>,
    bias: Vec<f32>,
    inputs: usize,
    outputs: usize,
}

struct Layer {
    /// Query, key and value projections side by side: `(hidden, 3 hidden)`.
    qkv: Linear,
    attention_out: Linear,
    attention_norm: Norm,
    up: Linear,
    down: Linear,
    output_norm: Norm,
}

/// What the forward pass needs of the model's `config.json`.
#[derive(Debug, Clone, Deserialize)]
pub struct Config {
    pub vocab_size: usize,
    pub hidden_size: usize,
    pub num_hidden_layers: usize,
    pub num_attention_heads: usize,
    pub intermediate_size: usize,
    pub max_position_embeddings: usize,
    pub type_vocab_size: usize,
    pub layer_norm_eps: f64,
    pub hidden_act: String,
    #[serde(default)]
    pub position_embedding_type: Option<String>,
}

impl Config {
    /// The configurations this encoder computes exactly; anything else is
    /// refused with the reason rather than run approximately.
    fn check(&self) -> Result<(), String> {
        if self.hidden_act != "gelu" {
            return Err(format!(
                "hidden_act {:?} is not supported (only \"gelu\")",
                self.hidden_act
            ));
        }
        if let Some(kind) = self.position_embedding_type.as_deref() {
            if kind != "absolute" {
                return Err(format!("position_embedding_type {kind:?} is not supported"));
            }
        }
        let sizes = [
            self.vocab_size,
            self.hidden_size,
            self.num_hidden_layers,
            self.num_attention_heads,
            self.intermediate_size,
            self.max_position_embeddings,
            self.type_vocab_size,
        ];
        if sizes.contains(&0) {
            return Err("a size in the config is 0".into());
        }
        if self.hidden_size % self.num_attention_heads != 0 {
            return Err(format!(
                "hidden_size {} is not a multiple of num_attention_heads {}",
                self.hidden_size, self.num_attention_heads
            ));
        }
        Ok(())
    }
}

/// Why a forward pass was refused (the weights are fine; the input is not).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum InputError {
    #[error("token id {id} is outside the model's vocabulary of {vocab}")]
    TokenId { id: u32, vocab: usize },
    #[error("token type {id} is outside the model's {types} types")]
    TokenType { id: u32, types: usize },
    #[error("{width} tokens is more than the model's {max} positions")]
    TooLong { width: usize, max: usize },
    #[error("{got} token ids for {rows} rows of {width}")]
    Shape {
        got: usize,
        rows: usize,
        width: usize,
    },
}

/// The loaded encoder.
pub struct Encoder {
    hidden: usize,
    heads: usize,
    eps: f32,
    max_positions: usize,
    word: Vec<f32>,
    position: Vec<f32>,
    token_type: Vec<f32>,
    embedding_norm: Norm,
    layers: Vec<Layer>,
}

/// One batch of token rows, each padded to `width`; `mask` is 1 on real
/// tokens, 0 on padding.
pub struct Batch<'a> {
    pub ids: &'a [u32],
    pub type_ids: &'a [u32],
    pub mask: &'a [u32],
    pub rows: usize,
    pub width: usize,
}

/// Products below this many multiply-adds run on one thread: sharing them
/// out costs more than it saves (a 24-token query's smallest is 3.5 M).
const MIN_SHARED_MACS: usize = 1 << 20;
/// Fewest output columns one worker's part of a product gets.
const MIN_PART_COLUMNS: usize = 64;
/// Column parts are rounded to this, gemm's widest register tile (f32, AVX-512).
const PART_ALIGN: usize = 16;

impl Encoder {
    /// Read the weights of a `BertModel` checkpoint (names as Hugging Face
    /// writes them, with or without a `bert.` prefix).
    pub fn load(st: &MmapedSafetensors, config: &Config) -> Result<Encoder, String> {
        config.check()?;
        let prefix = if st.get("bert.embeddings.word_embeddings.weight").is_ok() {
            "bert."
        } else {
            ""
        };
        let h = config.hidden_size;
        let get = |name: &str, shape: &[usize]| read_f32(st, &format!("{prefix}{name}"), shape);
        let norm = |name: &str| -> Result<Norm, String> {
            Ok(Norm {
                gamma: get(&format!("{name}.weight"), &[h])?,
                beta: get(&format!("{name}.bias"), &[h])?,
            })
        };
        let linear = |name: &str, inputs: usize, outputs: usize| -> Result<Linear, String> {
            let raw = get(&format!("{name}.weight"), &[outputs, inputs])?;
            Ok(Linear {
                weight: transpose(&raw, outputs, inputs),
                bias: get(&format!("{name}.bias"), &[outputs])?,
                inputs,
                outputs,
            })
        };
        let mut layers = Vec::with_capacity(config.num_hidden_layers);
        for i in 0..config.num_hidden_layers {
            let p = format!("encoder.layer.{i}");
            let parts =
                ["query", "key", "value"].map(|n| linear(&format!("{p}.attention.self.{n}"), h, h));
            let [q, k, v] = parts;
            layers.push(Layer {
                qkv: side_by_side(&[q?, k?, v?]),
                attention_out: linear(&format!("{p}.attention.output.dense"), h, h)?,
                attention_norm: norm(&format!("{p}.attention.output.LayerNorm"))?,
                up: linear(
                    &format!("{p}.intermediate.dense"),
                    h,
                    config.intermediate_size,
                )?,
                down: linear(&format!("{p}.output.dense"), config.intermediate_size, h)?,
                output_norm: norm(&format!("{p}.output.LayerNorm"))?,
            });
        }
        Ok(Encoder {
            hidden: h,
            heads: config.num_attention_heads,
            eps: config.layer_norm_eps as f32,
            max_positions: config.max_position_embeddings,
            word: get("embeddings.word_embeddings.weight", &[config.vocab_size, h])?,
            position: get(
                "embeddings.position_embeddings.weight",
                &[config.max_position_embeddings, h],
            )?,
            token_type: get(
                "embeddings.token_type_embeddings.weight",
                &[config.type_vocab_size, h],
            )?,
            embedding_norm: norm("embeddings.LayerNorm")?,
            layers,
        })
    }

    /// Width of the token vectors.
    pub fn hidden_size(&self) -> usize {
        self.hidden
    }

    /// The last layer's token vectors, `(rows × width, hidden)` row-major.
    /// Padding rows hold values too; only the mask says which to use.
    pub fn forward(&self, batch: &Batch<'_>) -> Result<Vec<f32>, InputError> {
        let tokens = batch.rows * batch.width;
        for len in [batch.ids.len(), batch.type_ids.len(), batch.mask.len()] {
            if len != tokens {
                return Err(InputError::Shape {
                    got: len,
                    rows: batch.rows,
                    width: batch.width,
                });
            }
        }
        let mut x = self.embed(batch)?;
        for layer in &self.layers {
            x = self.layer(layer, x, batch);
        }
        Ok(x)
    }

    /// Sum of the three embeddings of every token, normalised.
    fn embed(&self, batch: &Batch<'_>) -> Result<Vec<f32>, InputError> {
        let h = self.hidden;
        if batch.width > self.max_positions {
            return Err(InputError::TooLong {
                width: batch.width,
                max: self.max_positions,
            });
        }
        let vocab = self.word.len() / h;
        let types = self.token_type.len() / h;
        let mut x = vec![0f32; batch.ids.len() * h];
        for (i, out) in x.chunks_exact_mut(h).enumerate() {
            let (id, ty) = (batch.ids[i], batch.type_ids[i]);
            let word = self
                .word
                .get(id as usize * h..(id as usize + 1) * h)
                .ok_or(InputError::TokenId { id, vocab })?;
            let kind = self
                .token_type
                .get(ty as usize * h..(ty as usize + 1) * h)
                .ok_or(InputError::TokenType { id: ty, types })?;
            let position = i % batch.width;
            let pos = &self.position[position * h..(position + 1) * h];
            for (((o, &w), &t), &p) in out.iter_mut().zip(word).zip(kind).zip(pos) {
                *o = w + t + p;
            }
        }
        layer_norm(&mut x, &self.embedding_norm, self.eps);
        Ok(x)
    }

    fn layer(&self, layer: &Layer, x: Vec<f32>, batch: &Batch<'_>) -> Vec<f32> {
        let m = x.len() / self.hidden;
        let qkv = layer.qkv.apply(&x, m, false);
        let context = self.attention(&qkv, batch);
        let mut a = layer.attention_out.apply(&context, m, false);
        add_assign(&mut a, &x);
        layer_norm(&mut a, &layer.attention_norm, self.eps);
        let up = layer.up.apply(&a, m, true);
        let mut y = layer.down.apply(&up, m, false);
        add_assign(&mut y, &a);
        layer_norm(&mut y, &layer.output_norm, self.eps);
        y
    }

    /// Scaled dot-product attention of every head of every row, masked keys
    /// left out; the heads' outputs side by side, `(tokens, hidden)`.
    fn attention(&self, qkv: &[f32], batch: &Batch<'_>) -> Vec<f32> {
        let (h, width) = (self.hidden, batch.width);
        let head = h / self.heads;
        let scale = 1.0 / (head as f32).sqrt();
        let stride = 3 * h;
        let mut context = vec![0f32; batch.rows * width * h];
        let out = SharedOut(context.as_mut_ptr());
        (0..batch.rows * self.heads)
            .into_par_iter()
            .for_each(|item| {
                let (row, hd) = (item / self.heads, item % self.heads);
                let first = row * width;
                let mask = &batch.mask[first..first + width];
                let q = &qkv[first * stride + hd * head..];
                let k = &q[h..];
                let v = &q[2 * h..];
                let mut scores = vec![0f32; width * width];
                // SAFETY: every pointer and stride below stays inside its
                // buffer: q/k/v rows are `stride` apart in `qkv` and hold
                // `head` values from their start; `scores` is width × width;
                // this item writes only its own row block and head columns of
                // `context`, which no other item touches.
                unsafe {
                    gemm::gemm(
                        width,
                        width,
                        head,
                        scores.as_mut_ptr(),
                        1,
                        width as isize,
                        false,
                        q.as_ptr(),
                        1,
                        stride as isize,
                        k.as_ptr(),
                        stride as isize,
                        1,
                        0.0,
                        scale,
                        false,
                        false,
                        false,
                        gemm::Parallelism::None,
                    );
                }
                for s in scores.chunks_exact_mut(width) {
                    masked_softmax(s, mask);
                }
                unsafe {
                    gemm::gemm(
                        width,
                        head,
                        width,
                        out.get().add(first * h + hd * head),
                        1,
                        h as isize,
                        false,
                        scores.as_ptr(),
                        1,
                        width as isize,
                        v.as_ptr(),
                        1,
                        stride as isize,
                        0.0,
                        1.0,
                        false,
                        false,
                        false,
                        gemm::Parallelism::None,
                    );
                }
            });
        context
    }
}

impl Linear {
    /// `x W + b` for `m` rows of `x`, with GELU after when `gelu`; one part
    /// of the output columns per rayon worker when the product is large
    /// enough to share.
    fn apply(&self, x: &[f32], m: usize, gelu: bool) -> Vec<f32> {
        let (n, k) = (self.outputs, self.inputs);
        let parts = if m * n * k < MIN_SHARED_MACS {
            1
        } else {
            rayon::current_num_threads().min(n / MIN_PART_COLUMNS)
        };
        self.apply_in_parts(x, m, gelu, parts)
    }

    /// [`Linear::apply`] with the output columns cut into `parts` (at least 1).
    fn apply_in_parts(&self, x: &[f32], m: usize, gelu: bool, parts: usize) -> Vec<f32> {
        let (n, k) = (self.outputs, self.inputs);
        assert_eq!(x.len(), m * k, "input rows of the wrong width");
        let mut y = vec![0f32; m * n];
        for row in y.chunks_exact_mut(n) {
            row.copy_from_slice(&self.bias);
        }
        let part = n
            .div_ceil(parts.max(1))
            .next_multiple_of(PART_ALIGN)
            .min(n)
            .max(1);
        let out = SharedOut(y.as_mut_ptr());
        (0..n.div_ceil(part)).into_par_iter().for_each(|p| {
            let (n0, n1) = (p * part, ((p + 1) * part).min(n));
            // SAFETY: `x` is m × k, the weight k × n and `y` m × n, all
            // row-major; this part reads and writes columns n0..n1 only, and
            // the parts' column ranges are disjoint.
            unsafe {
                gemm::gemm(
                    m,
                    n1 - n0,
                    k,
                    out.get().add(n0),
                    1,
                    n as isize,
                    true,
                    x.as_ptr(),
                    1,
                    k as isize,
                    self.weight.as_ptr().add(n0),
                    1,
                    n as isize,
                    1.0,
                    1.0,
                    false,
                    false,
                    false,
                    gemm::Parallelism::None,
                );
                if gelu {
                    for r in 0..m {
                        let cols =
                            std::slice::from_raw_parts_mut(out.get().add(r * n + n0), n1 - n0);
                        cols.iter_mut().for_each(|v| *v = gelu_erf(*v));
                    }
                }
            }
        });
        y
    }
}

/// A buffer that workers write disjoint parts of. Reached only through
/// `get`, so closures capture the whole wrapper (which is Sync), not the
/// raw pointer field.
#[derive(Clone, Copy)]
struct SharedOut(*mut f32);
// SAFETY: the users above write disjoint regions and the buffer outlives the
// parallel loop that uses it.
unsafe impl Send for SharedOut {}
unsafe impl Sync for SharedOut {}
impl SharedOut {
    fn get(self) -> *mut f32 {
        self.0
    }
}

/// Softmax over the keys whose mask is 1; the others get weight 0 (as the
/// `f32::MIN` bias of Hugging Face's extended attention mask gives them).
fn masked_softmax(scores: &mut [f32], mask: &[u32]) {
    let max = scores
        .iter()
        .zip(mask)
        .filter(|(_, &m)| m != 0)
        .map(|(&s, _)| s)
        .fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0f32;
    for (s, &m) in scores.iter_mut().zip(mask) {
        *s = if m != 0 { (*s - max).exp() } else { 0.0 };
        sum += *s;
    }
    if sum > 0.0 {
        let inv = 1.0 / sum;
        scores.iter_mut().for_each(|s| *s *= inv);
    }
}

fn add_assign(a: &mut [f32], b: &[f32]) {
    a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
}

/// LayerNorm of every `gamma.len()`-wide row in place (biased variance, as torch).
fn layer_norm(x: &mut [f32], norm: &Norm, eps: f32) {
    let h = norm.gamma.len();
    for row in x.chunks_exact_mut(h) {
        let mean = row.iter().sum::<f32>() / h as f32;
        let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / h as f32;
        let inv = 1.0 / (var + eps).sqrt();
        for ((v, g), b) in row.iter_mut().zip(&norm.gamma).zip(&norm.beta) {
            *v = (*v - mean) * inv * g + b;
        }
    }
}

/// GELU with the exact erf: `x/2 (1 + erf(x/√2))`.
#[inline]
fn gelu_erf(x: f32) -> f32 {
    0.5 * x * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2))
}

/// erf in f32 to a few ulp, without branches so a loop of it vectorises: the
/// odd-over-even rational approximation on [-4, 4] that Eigen and XLA use
/// (outside it erf rounds to ±1 in f32). libm's erff, called per element,
/// was ~10 % of a query. Plain multiply-adds, not `mul_add`: without FMA
/// in the build's target that is a call into libm per operation.
#[inline]
#[allow(clippy::excessive_precision)]
fn erf(x: f32) -> f32 {
    const ALPHA: [f32; 7] = [
        -2.72614225801306e-10,
        2.77068142495902e-08,
        -2.10102402082508e-06,
        -5.69250639462346e-05,
        -7.34990630326855e-04,
        -2.95459980854025e-03,
        -1.60960333262415e-02,
    ];
    const BETA: [f32; 5] = [
        -1.45660718464996e-05,
        -2.13374055278905e-04,
        -1.68282697438203e-03,
        -7.37332916720468e-03,
        -1.42647390514189e-02,
    ];
    let x = x.clamp(-4.0, 4.0);
    let x2 = x * x;
    let p = ALPHA[1..].iter().fold(ALPHA[0], |p, &a| x2 * p + a);
    let q = BETA[1..].iter().fold(BETA[0], |q, &b| x2 * q + b);
    x * p / q
}

/// Read an f32 tensor of exactly `shape`.
fn read_f32(st: &MmapedSafetensors, name: &str, shape: &[usize]) -> Result<Vec<f32>, String> {
    let view = st.get(name).map_err(|e| format!("{name}: {e}"))?;
    let f32 = matches!(DType::try_from(view.dtype()), Ok(DType::F32));
    if !f32 || view.shape() != shape {
        return Err(format!(
            "{name}: {:?} {:?}, expected F32 {shape:?}",
            view.dtype(),
            view.shape()
        ));
    }
    let bytes = view.data();
    if bytes.len() != shape.iter().product::<usize>() * 4 {
        return Err(format!("{name}: {} bytes for shape {shape:?}", bytes.len()));
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

/// The `(cols, rows)` transpose of a row-major `(rows, cols)` matrix. Goes
/// through a 16×16 tile so both sides are touched a cache line at a time.
fn transpose(a: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    const B: usize = 16;
    let mut t = vec![0f32; rows * cols];
    for r0 in (0..rows).step_by(B) {
        for c0 in (0..cols).step_by(B) {
            for c in c0..(c0 + B).min(cols) {
                for r in r0..(r0 + B).min(rows) {
                    t[c * rows + r] = a[r * cols + c];
                }
            }
        }
    }
    t
}

/// Dense layers with the same inputs as one, their outputs side by side.
fn side_by_side(parts: &[Linear]) -> Linear {
    let inputs = parts[0].inputs;
    let outputs: usize = parts.iter().map(|p| p.outputs).sum();
    let mut weight = Vec::with_capacity(inputs * outputs);
    for r in 0..inputs {
        for p in parts {
            weight.extend_from_slice(&p.weight[r * p.outputs..(r + 1) * p.outputs]);
        }
    }
    Linear {
        weight,
        bias: parts.iter().flat_map(|p| p.bias.iter().copied()).collect(),
        inputs,
        outputs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Tensor};
    use std::collections::HashMap;

    /// Deterministic values in [-scale, scale) (xorshift).
    struct Noise(u64);
    impl Noise {
        fn take(&mut self, n: usize, scale: f32) -> Vec<f32> {
            (0..n)
                .map(|_| {
                    self.0 ^= self.0 << 13;
                    self.0 ^= self.0 >> 7;
                    self.0 ^= self.0 << 17;
                    ((self.0 >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * scale
                })
                .collect()
        }
    }

    #[test]
    fn erf_is_within_a_few_ulp_of_libm() {
        let mut worst = 0f64;
        for i in -60_000..=60_000 {
            let x = i as f32 * 1e-4;
            let want = libm::erf(f64::from(x));
            worst = worst.max((f64::from(erf(x)) - want).abs());
        }
        assert!(worst < 4e-7, "max |erf - libm| {worst:e}");
        assert_eq!(erf(30.0), 1.0);
        assert_eq!(erf(-30.0), -1.0);
        assert_eq!(erf(0.0), 0.0);
    }

    fn naive_linear(x: &[f32], w_out_in: &[f32], b: &[f32], inputs: usize) -> Vec<f32> {
        x.chunks_exact(inputs)
            .flat_map(|row| {
                b.iter().enumerate().map(move |(o, &bias)| {
                    let w = &w_out_in[o * inputs..(o + 1) * inputs];
                    bias + row.iter().zip(w).map(|(a, b)| a * b).sum::<f32>()
                })
            })
            .collect()
    }

    fn max_diff(a: &[f32], b: &[f32]) -> f32 {
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max)
    }

    #[test]
    fn a_product_cut_into_parts_equals_the_whole() {
        let mut noise = Noise(7);
        let (m, k, n) = (5, 24, 83);
        let w_out_in = noise.take(n * k, 1.0);
        let linear = Linear {
            weight: transpose(&w_out_in, n, k),
            bias: noise.take(n, 1.0),
            inputs: k,
            outputs: n,
        };
        let x = noise.take(m * k, 1.0);
        let want = naive_linear(&x, &w_out_in, &linear.bias, k);
        for parts in [1, 2, 3, 5, 200] {
            let got = linear.apply_in_parts(&x, m, false, parts);
            assert!(max_diff(&got, &want) < 1e-5, "{parts} parts");
            let gelu = linear.apply_in_parts(&x, m, true, parts);
            let want_gelu: Vec<f32> = want
                .iter()
                .map(|&v| {
                    (0.5 * f64::from(v) * (1.0 + libm::erf(f64::from(v) / 2f64.sqrt()))) as f32
                })
                .collect();
            assert!(max_diff(&gelu, &want_gelu) < 1e-5, "{parts} parts, GELU");
        }
    }

    /// A small random BERT, written to a safetensors file the way Hugging
    /// Face names its tensors, against a forward pass written plainly here.
    #[test]
    fn forward_equals_a_plain_bert_on_a_padded_batch() {
        let config = Config {
            vocab_size: 50,
            hidden_size: 64,
            num_hidden_layers: 2,
            num_attention_heads: 4,
            intermediate_size: 256,
            max_position_embeddings: 40,
            type_vocab_size: 2,
            layer_norm_eps: 1e-12,
            hidden_act: "gelu".into(),
            position_embedding_type: None,
        };
        let (h, inter) = (config.hidden_size, config.intermediate_size);
        let mut noise = Noise(42);
        let mut raw: HashMap<String, (Vec<f32>, Vec<usize>)> = HashMap::new();
        let mut put = |name: String, shape: Vec<usize>, scale: f32| {
            let v = noise.take(shape.iter().product(), scale);
            raw.insert(name, (v, shape));
        };
        put("embeddings.word_embeddings.weight".into(), vec![50, h], 1.0);
        put(
            "embeddings.position_embeddings.weight".into(),
            vec![40, h],
            0.5,
        );
        put(
            "embeddings.token_type_embeddings.weight".into(),
            vec![2, h],
            0.5,
        );
        put("embeddings.LayerNorm.weight".into(), vec![h], 1.0);
        put("embeddings.LayerNorm.bias".into(), vec![h], 0.2);
        for l in 0..2 {
            let p = format!("encoder.layer.{l}");
            for (name, out, inp) in [
                ("attention.self.query", h, h),
                ("attention.self.key", h, h),
                ("attention.self.value", h, h),
                ("attention.output.dense", h, h),
                ("intermediate.dense", inter, h),
                ("output.dense", h, inter),
            ] {
                put(format!("{p}.{name}.weight"), vec![out, inp], 0.3);
                put(format!("{p}.{name}.bias"), vec![out], 0.1);
            }
            for norm in ["attention.output.LayerNorm", "output.LayerNorm"] {
                put(format!("{p}.{norm}.weight"), vec![h], 1.0);
                put(format!("{p}.{norm}.bias"), vec![h], 0.2);
            }
        }
        let tensors: HashMap<String, Tensor> = raw
            .iter()
            .map(|(k, (v, s))| {
                (
                    k.clone(),
                    Tensor::from_vec(v.clone(), s.as_slice(), &Device::Cpu).unwrap(),
                )
            })
            .collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.safetensors");
        candle_core::safetensors::save(&tensors, &path).unwrap();
        // SAFETY: the file was just written and nothing else touches it.
        let st = unsafe { MmapedSafetensors::new(&path) }.unwrap();
        let encoder = Encoder::load(&st, &config).unwrap();

        // Three rows, the last two padded; 3 × 30 tokens make the larger
        // products shared between workers.
        let (rows, width) = (3, 30);
        let lens = [30, 17, 4];
        let mut ids = vec![0u32; rows * width];
        let mut types = vec![0u32; rows * width];
        let mut mask = vec![0u32; rows * width];
        for (r, &len) in lens.iter().enumerate() {
            for t in 0..len {
                ids[r * width + t] = ((r * 31 + t * 7) % 50) as u32;
                types[r * width + t] = u32::from(t >= len / 2);
                mask[r * width + t] = 1;
            }
        }
        let batch = Batch {
            ids: &ids,
            type_ids: &types,
            mask: &mask,
            rows,
            width,
        };
        let got = encoder.forward(&batch).unwrap();

        let w = |name: &str| &raw[name].0;
        let ln = |x: &mut [f32], name: &str| {
            let (g, b) = (w(&format!("{name}.weight")), w(&format!("{name}.bias")));
            for row in x.chunks_exact_mut(h) {
                let mean = row.iter().map(|&v| f64::from(v)).sum::<f64>() / h as f64;
                let var = row
                    .iter()
                    .map(|&v| (f64::from(v) - mean).powi(2))
                    .sum::<f64>()
                    / h as f64;
                for (i, v) in row.iter_mut().enumerate() {
                    *v = ((f64::from(*v) - mean) / (var + 1e-12).sqrt()) as f32 * g[i] + b[i];
                }
            }
        };
        for r in 0..rows {
            let len = lens[r];
            let mut x: Vec<f32> = (0..width)
                .flat_map(|t| {
                    let (id, ty) = (ids[r * width + t] as usize, types[r * width + t] as usize);
                    (0..h).map(move |i| {
                        w("embeddings.word_embeddings.weight")[id * h + i]
                            + w("embeddings.position_embeddings.weight")[t * h + i]
                            + w("embeddings.token_type_embeddings.weight")[ty * h + i]
                    })
                })
                .collect();
            ln(&mut x, "embeddings.LayerNorm");
            for l in 0..2 {
                let p = format!("encoder.layer.{l}");
                let lin = |x: &[f32], name: &str, inputs: usize| {
                    naive_linear(
                        x,
                        w(&format!("{p}.{name}.weight")),
                        w(&format!("{p}.{name}.bias")),
                        inputs,
                    )
                };
                let q = lin(&x, "attention.self.query", h);
                let k = lin(&x, "attention.self.key", h);
                let v = lin(&x, "attention.self.value", h);
                let dh = h / 4;
                let mut ctx = vec![0f32; width * h];
                for head in 0..4 {
                    for i in 0..width {
                        let scores: Vec<f32> = (0..width)
                            .map(|j| {
                                let dot: f32 = (0..dh)
                                    .map(|d| q[i * h + head * dh + d] * k[j * h + head * dh + d])
                                    .sum();
                                dot / (dh as f32).sqrt() + if j < len { 0.0 } else { f32::MIN }
                            })
                            .collect();
                        let max = scores.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                        let e: Vec<f32> = scores.iter().map(|s| (s - max).exp()).collect();
                        let sum: f32 = e.iter().sum();
                        for d in 0..dh {
                            ctx[i * h + head * dh + d] = (0..width)
                                .map(|j| e[j] / sum * v[j * h + head * dh + d])
                                .sum();
                        }
                    }
                }
                let mut a = lin(&ctx, "attention.output.dense", h);
                a.iter_mut().zip(&x).for_each(|(a, x)| *a += x);
                ln(&mut a, &format!("{p}.attention.output.LayerNorm"));
                let u: Vec<f32> = lin(&a, "intermediate.dense", h)
                    .iter()
                    .map(|&v| {
                        (0.5 * f64::from(v) * (1.0 + libm::erf(f64::from(v) / 2f64.sqrt()))) as f32
                    })
                    .collect();
                let mut y = lin(&u, "output.dense", inter);
                y.iter_mut().zip(&a).for_each(|(y, a)| *y += a);
                ln(&mut y, &format!("{p}.output.LayerNorm"));
                x = y;
            }
            let ours = &got[r * width * h..(r * width + len) * h];
            let diff = max_diff(ours, &x[..len * h]);
            assert!(diff < 1e-4, "row {r}: max |diff| {diff:e}");
        }
    }

    #[test]
    fn bad_input_is_refused_not_a_panic() {
        let config = Config {
            vocab_size: 3,
            hidden_size: 4,
            num_hidden_layers: 0,
            num_attention_heads: 2,
            intermediate_size: 8,
            max_position_embeddings: 2,
            type_vocab_size: 1,
            layer_norm_eps: 1e-12,
            hidden_act: "gelu".into(),
            position_embedding_type: None,
        };
        assert!(config.check().unwrap_err().contains("0"));
        let config = Config {
            num_hidden_layers: 1,
            ..config
        };
        assert!(config.check().is_ok());
        let relu = Config {
            hidden_act: "relu".into(),
            ..config.clone()
        };
        assert!(relu.check().unwrap_err().contains("relu"));
        let odd_heads = Config {
            num_attention_heads: 3,
            ..config.clone()
        };
        assert!(odd_heads.check().is_err());
        let norm = || Norm {
            gamma: vec![1.0; 4],
            beta: vec![0.0; 4],
        };
        let encoder = Encoder {
            hidden: 4,
            heads: 2,
            eps: 1e-12,
            max_positions: 2,
            word: vec![0.5; 12],
            position: vec![0.1; 8],
            token_type: vec![0.0; 4],
            embedding_norm: norm(),
            layers: Vec::new(),
        };
        let run = |ids: &[u32], types: &[u32], rows, width| {
            let mask = vec![1u32; ids.len()];
            encoder.forward(&Batch {
                ids,
                type_ids: types,
                mask: &mask,
                rows,
                width,
            })
        };
        assert_eq!(
            run(&[0, 3], &[0, 0], 1, 2),
            Err(InputError::TokenId { id: 3, vocab: 3 })
        );
        assert_eq!(
            run(&[0, 1], &[0, 1], 1, 2),
            Err(InputError::TokenType { id: 1, types: 1 })
        );
        assert_eq!(
            run(&[0, 1, 2], &[0; 3], 1, 3),
            Err(InputError::TooLong { width: 3, max: 2 })
        );
        assert!(matches!(
            run(&[0, 1], &[0, 0], 2, 2),
            Err(InputError::Shape { .. })
        ));
        assert_eq!(run(&[0, 1], &[0, 0], 1, 2).unwrap().len(), 8);
    }
}
