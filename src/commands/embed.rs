//! `embed --text "…"`: print the embedding of one text (debugging, and checks
//! against reference embeddings). With --json exactly
//! `{"text": …, "tokens": n, "embedding": [384 floats]}`. Glue only: the model
//! is found by `rag::model` and run by `rag::embed`.

use crate::cli::GlobalArgs;
use crate::commands::common::load_embedder;
use crate::error;
use anyhow::Context;
use serde_json::json;

#[derive(Debug, clap::Args)]
pub struct EmbedArgs {
    /// The text to embed (may be empty: that is [CLS] [SEP]).
    #[arg(long, allow_hyphen_values = true)]
    pub text: String,
}

pub fn run(args: EmbedArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    let embedder = load_embedder(global)?;
    let e = embedder
        .embed(&args.text)
        .map_err(error::input)
        .context("embedding the text")?;
    if global.json {
        let doc = json!({ "text": args.text, "tokens": e.tokens, "embedding": e.vector });
        println!("{}", serde_json::to_string(&doc)?);
    } else {
        let values: Vec<String> = e.vector.iter().map(|x| x.to_string()).collect();
        println!("tokens: {}", e.tokens);
        println!(
            "embedding ({} floats): {}",
            e.vector.len(),
            values.join(" ")
        );
    }
    Ok(0)
}
