//! The sentence embedder: all-MiniLM-L6-v2 on the CPU in f32, as
//! sentence-transformers runs it: WordPiece tokens (truncated at 256, the
//! model's max_seq_length), the encoder (`bert`, weights read from the
//! safetensors file by candle) with its attention mask, the mean of the token
//! vectors over the mask, L2-normalised.
//!
//! It owns loading the verified files `model` found and turning text into
//! unit vectors. It must not find or check model files (that is `model`),
//! know about scenarios, or print anything.

use crate::rag::bert::{Batch, Config, Encoder, InputError};
use crate::rag::model::ModelFiles;
use candle_core::safetensors::MmapedSafetensors;
use std::path::{Path, PathBuf};
use tokenizers::{Encoding, Tokenizer, TruncationDirection, TruncationParams, TruncationStrategy};

/// Length of every embedding.
pub const EMBEDDING_DIM: usize = 384;
/// Longest input in tokens (sentence-transformers' max_seq_length); longer
/// text is truncated.
pub const MAX_SEQ_TOKENS: usize = 256;
/// Smallest norm divided by (as torch.nn.functional.normalize).
const NORM_FLOOR: f32 = 1e-12;
/// Texts per forward pass in [`Embedder::embed_many`].
const BATCH_SIZE: usize = 16;
/// Most padded tokens per real token a batch may carry.
const MAX_PADDING_RATIO: f64 = 1.25;

/// One text's embedding: a unit vector and the tokens it was made from.
#[derive(Debug, Clone, PartialEq)]
pub struct Embedding {
    pub vector: Vec<f32>,
    pub tokens: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum EmbedError {
    #[error("cannot load tokenizer {}: {message}", path.display())]
    Tokenizer { path: PathBuf, message: String },
    #[error("cannot read model config {}: {message}", path.display())]
    Config { path: PathBuf, message: String },
    #[error("cannot load model weights {}: {message}", path.display())]
    Weights { path: PathBuf, message: String },
    #[error("tokenizing failed: {0}")]
    Encode(String),
    #[error("model forward pass refused its input: {0}")]
    Forward(#[from] InputError),
    #[error("the model produced a non-finite embedding")]
    NotFinite,
}

/// A loaded model and tokenizer. Cheap to share across threads (`&Embedder`).
pub struct Embedder {
    encoder: Encoder,
    tokenizer: Tokenizer,
}

// Batch runners share one embedder across threads.
const _: fn() = || {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Embedder>();
};

impl Embedder {
    /// Load the tokenizer and the memory-mapped weights.
    pub fn load(files: &ModelFiles) -> Result<Embedder, EmbedError> {
        let tokenizer = load_tokenizer(&files.tokenizer)?;
        let config = load_config(&files.config)?;
        let weights_err = |message: String| EmbedError::Weights {
            path: files.safetensors.clone(),
            message,
        };
        // SAFETY: the file was verified by `model`; mapping it is sound as long as
        // nobody rewrites it in place while we load (the installer renames new
        // files in). The tensors are copied out; the map is dropped after load.
        let st = unsafe { MmapedSafetensors::new(&files.safetensors) }
            .map_err(|e| weights_err(e.to_string()))?;
        let encoder = Encoder::load(&st, &config).map_err(weights_err)?;
        Ok(Embedder { encoder, tokenizer })
    }

    /// The token ids the model sees for `text` ([CLS] … [SEP], truncated).
    pub fn tokenize(&self, text: &str) -> Result<Vec<u32>, EmbedError> {
        Ok(self.encode(text)?.get_ids().to_vec())
    }

    /// Embed one text. The empty string is valid ([CLS] [SEP]).
    pub fn embed(&self, text: &str) -> Result<Embedding, EmbedError> {
        let encoding = self.encode(text)?;
        let mut out = self.forward(&[&encoding])?;
        out.pop().ok_or(EmbedError::NotFinite)
    }

    /// Embed many texts, in order; each result equals `embed` of that text (to
    /// float rounding). Texts of similar length are batched together so
    /// padding stays small.
    pub fn embed_many(&self, texts: &[&str]) -> Result<Vec<Embedding>, EmbedError> {
        let encodings = texts
            .iter()
            .map(|t| self.encode(t))
            .collect::<Result<Vec<_>, _>>()?;
        let lengths: Vec<usize> = encodings.iter().map(Encoding::len).collect();
        let mut results: Vec<Option<Embedding>> = vec![None; encodings.len()];
        for chunk in batches(&lengths) {
            let batch: Vec<&Encoding> = chunk.iter().map(|&i| &encodings[i]).collect();
            for (&i, embedding) in chunk.iter().zip(self.forward(&batch)?) {
                results[i] = Some(embedding);
            }
        }
        results
            .into_iter()
            .map(|r| r.ok_or(EmbedError::NotFinite))
            .collect()
    }

    fn encode(&self, text: &str) -> Result<Encoding, EmbedError> {
        self.tokenizer
            .encode_fast(text, true)
            .map_err(|e| EmbedError::Encode(e.to_string()))
    }

    /// One forward pass over a batch padded to its longest member, then masked
    /// mean pooling and normalisation.
    fn forward(&self, batch: &[&Encoding]) -> Result<Vec<Embedding>, EmbedError> {
        let rows = batch.len();
        let width = batch.iter().map(|e| e.len()).max().unwrap_or(0);
        let mut ids = vec![0u32; rows * width];
        let mut type_ids = vec![0u32; rows * width];
        let mut mask = vec![0u32; rows * width];
        for (row, encoding) in batch.iter().enumerate() {
            let start = row * width;
            let n = encoding.len();
            ids[start..start + n].copy_from_slice(encoding.get_ids());
            type_ids[start..start + n].copy_from_slice(encoding.get_type_ids());
            mask[start..start + n].copy_from_slice(encoding.get_attention_mask());
        }
        let input = Batch {
            ids: &ids,
            type_ids: &type_ids,
            mask: &mask,
            rows,
            width,
        };
        // The pass runs on one of rayon's workers, so the parts of each
        // product are shared with a worker still spinning from the previous
        // one, instead of this thread handing each of them to the pool and
        // sleeping until it is done.
        let hidden = rayon::scope(|_| self.encoder.forward(&input))?;
        let dim = self.encoder.hidden_size();
        (0..rows)
            .map(|row| {
                let tokens = &hidden[row * width * dim..(row + 1) * width * dim];
                let row_mask = &mask[row * width..(row + 1) * width];
                let vector = mean_pool_normalized(tokens, row_mask, dim)?;
                Ok(Embedding {
                    vector,
                    tokens: batch[row].len(),
                })
            })
            .collect()
    }
}

/// Group text indices into batches: sorted by length, a batch holds at most
/// [`BATCH_SIZE`] texts and is closed before padding would make it more than
/// [`MAX_PADDING_RATIO`] times the tokens it really has.
fn batches(lengths: &[usize]) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..lengths.len()).collect();
    order.sort_by_key(|&i| lengths[i]);
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut current: Vec<usize> = Vec::new();
    let mut tokens = 0usize;
    for i in order {
        let len = lengths[i];
        let padded = (current.len() + 1) * len;
        let too_wasteful = padded as f64 > MAX_PADDING_RATIO * (tokens + len) as f64;
        if !current.is_empty() && (current.len() == BATCH_SIZE || too_wasteful) {
            out.push(std::mem::take(&mut current));
            tokens = 0;
        }
        current.push(i);
        tokens += len;
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// Mean of the token vectors whose mask is 1, scaled to unit length.
fn mean_pool_normalized(tokens: &[f32], mask: &[u32], dim: usize) -> Result<Vec<f32>, EmbedError> {
    let mut sum = vec![0f64; dim];
    let mut count = 0usize;
    for (token, _) in tokens.chunks_exact(dim).zip(mask).filter(|(_, &m)| m != 0) {
        for (s, &x) in sum.iter_mut().zip(token) {
            *s += f64::from(x);
        }
        count += 1;
    }
    let count = count.max(1) as f64;
    let mean: Vec<f32> = sum.iter().map(|s| (s / count) as f32).collect();
    let norm = mean
        .iter()
        .map(|x| x * x)
        .sum::<f32>()
        .sqrt()
        .max(NORM_FLOOR);
    let vector: Vec<f32> = mean.iter().map(|x| x / norm).collect();
    if vector.iter().all(|x| x.is_finite()) {
        Ok(vector)
    } else {
        Err(EmbedError::NotFinite)
    }
}

/// The tokenizer with the file's fixed 128-padding turned off and truncation
/// at [`MAX_SEQ_TOKENS`] (the file ships 128, sentence-transformers uses 256).
fn load_tokenizer(path: &Path) -> Result<Tokenizer, EmbedError> {
    let err = |message: String| EmbedError::Tokenizer {
        path: path.to_path_buf(),
        message,
    };
    let mut tokenizer = Tokenizer::from_file(path).map_err(|e| err(e.to_string()))?;
    tokenizer.with_padding(None);
    tokenizer
        .with_truncation(Some(TruncationParams {
            direction: TruncationDirection::Right,
            max_length: MAX_SEQ_TOKENS,
            strategy: TruncationStrategy::LongestFirst,
            stride: 0,
        }))
        .map_err(|e| err(e.to_string()))?;
    Ok(tokenizer)
}

fn load_config(path: &Path) -> Result<Config, EmbedError> {
    let err = |message: String| EmbedError::Config {
        path: path.to_path_buf(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    let config: Config = serde_json::from_slice(&bytes).map_err(|e| err(e.to_string()))?;
    if config.hidden_size != EMBEDDING_DIM {
        return Err(err(format!(
            "hidden_size is {}, expected {EMBEDDING_DIM}",
            config.hidden_size
        )));
    }
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pooling_ignores_masked_tokens_and_normalises() {
        let tokens = [3.0, 0.0, 3.0, 8.0, 100.0, -100.0];
        let v = mean_pool_normalized(&tokens, &[1, 1, 0], 2).unwrap();
        assert!(
            (v[0] - 0.6).abs() < 1e-6 && (v[1] - 0.8).abs() < 1e-6,
            "{v:?}"
        );
    }

    #[test]
    fn batches_group_similar_lengths_and_keep_every_index() {
        let lengths = [24, 2, 256, 26, 9, 11, 17, 18];
        let groups = batches(&lengths);
        let mut all: Vec<usize> = groups.concat();
        all.sort_unstable();
        assert_eq!(all, (0..lengths.len()).collect::<Vec<_>>());
        for g in &groups {
            let max = g.iter().map(|&i| lengths[i]).max().unwrap();
            let sum: usize = g.iter().map(|&i| lengths[i]).sum();
            assert!(g.len() == 1 || (g.len() * max) as f64 <= MAX_PADDING_RATIO * sum as f64);
        }
        assert!(groups.iter().any(|g| g == &vec![2]), "{groups:?}");
        assert_eq!(batches(&[10; 40]).len(), 3);
        assert!(batches(&[]).is_empty());
    }

    #[test]
    fn zero_vector_stays_zero_not_nan() {
        let v = mean_pool_normalized(&[0.0; 4], &[1, 1], 2).unwrap();
        assert_eq!(v, vec![0.0, 0.0]);
        assert!(mean_pool_normalized(&[f32::NAN, 0.0], &[1], 2).is_err());
    }
}
