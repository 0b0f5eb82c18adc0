//! `retrieve`: a dry run of the RAG half — describe (from text, a scene file or
//! lines of a file), embed, find the nearest scenario, print its parameters.

use crate::cli::GlobalArgs;
use crate::commands::common::{human, load_retriever, Query, Retriever, DEFAULT_TOP_K};
use crate::commands::describe::{parse_xy, PerceptionFlags};
use crate::error;
use crate::perception;
use crate::rag::report::Retrieved;
use crate::scene::Scene;
use clap::ArgGroup;
use std::io::{BufRead, Write};
use std::path::PathBuf;

/// Lines of a `--text-file` embedded together: several of the embedder's
/// batches, yet small enough that results of a long file keep coming.
const QUERIES_PER_CHUNK: usize = 64;

#[derive(Debug, clap::Args)]
#[command(group(ArgGroup::new("query").required(true).args(["text", "text_file", "scene", "image"])))]
pub struct RetrieveArgs {
    /// The scene description to embed, e.g. "two humans before the gate".
    #[arg(long)]
    pub text: Option<String>,
    /// A file with one query per non-empty line; prints one result per line
    /// (JSON Lines with --json). The lines are embedded in batches. `-`
    /// reads standard input and answers each line as soon as it arrives (a
    /// long-running process that scripts pipe queries into).
    #[arg(long, value_name = "FILE")]
    pub text_file: Option<PathBuf>,
    /// A scene file: its ground truth is described, then retrieved.
    #[arg(long, value_name = "S.json")]
    pub scene: Option<PathBuf>,
    /// A top-down image of the arena: Molmo points at humans, stands and the
    /// gate, the scene is built from the points, then described and retrieved.
    #[arg(long, value_name = "IMG", requires_all = ["start", "goal"])]
    pub image: Option<PathBuf>,
    /// The swarm's start in arena metres (with --image).
    #[arg(long, value_name = "X,Y", value_parser = parse_xy, allow_hyphen_values = true)]
    pub start: Option<[f64; 2]>,
    /// The goal in arena metres (with --image).
    #[arg(long, value_name = "X,Y", value_parser = parse_xy, allow_hyphen_values = true)]
    pub goal: Option<[f64; 2]>,
    #[command(flatten)]
    pub perception: PerceptionFlags,
    /// The paper's plain embedding nearest neighbour, without re-ranking by
    /// the features read from the text (for comparison; see `db eval`).
    #[arg(long)]
    pub embedding_only: bool,
    /// How many nearest scenarios to list.
    #[arg(long, default_value_t = DEFAULT_TOP_K as u64, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub top_k: u64,
}

pub fn run(args: RetrieveArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    let top_k = args.top_k as usize;
    // Validate cheap inputs before loading the model.
    let mut preloaded = None;
    let queries: Vec<Query> = if let Some(t) = &args.text {
        if t.trim().is_empty() {
            return Err(error::input(anyhow::anyhow!("--text: the query is empty")));
        }
        vec![Query::text(t.clone())]
    } else if args.text_file.as_deref() == Some(std::path::Path::new("-")) {
        let mut retriever = load_retriever(global)?;
        retriever.embedding_only = args.embedding_only;
        return answer_stdin(&retriever, top_k, global);
    } else if let Some(f) = &args.text_file {
        let content = std::fs::read_to_string(f)
            .map_err(|e| error::input(anyhow::anyhow!("{}: cannot read: {e}", f.display())))?;
        let lines: Vec<Query> = content
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .map(Query::text)
            .collect();
        if lines.is_empty() {
            return Err(error::input(anyhow::anyhow!(
                "{}: holds no non-empty line to query",
                f.display()
            )));
        }
        lines
    } else if let Some(s) = &args.scene {
        let scene = Scene::load(s).map_err(error::input)?;
        vec![Query::of_scene(&scene)]
    } else if let (Some(img), Some(start), Some(goal)) = (&args.image, args.start, args.goal) {
        // Load the model first: a missing model should not cost a VLM round trip.
        preloaded = Some(load_retriever(global)?);
        let opts = args.perception.options(img.clone(), start, goal)?;
        let p = perception::perceive(&opts).map_err(|e| e.into_cli())?;
        if !global.quiet {
            for w in &p.warnings {
                eprintln!("warning: {w}");
            }
        }
        vec![Query::of_perception(&p)]
    } else {
        return Err(error::input(anyhow::anyhow!(
            "give one of --text, --text-file, --scene or --image with --start and --goal"
        )));
    };
    let mut retriever = match preloaded {
        Some(r) => r,
        None => load_retriever(global)?,
    };
    retriever.embedding_only = args.embedding_only;
    // A text file's lines go through the model a chunk at a time (the
    // results of a chunk print together, in order): batching shares one
    // pass over the weights between its queries.
    let mut queries = queries.into_iter().peekable();
    while queries.peek().is_some() {
        let chunk: Vec<Query> = queries.by_ref().take(QUERIES_PER_CHUNK).collect();
        let out = std::io::stdout();
        let mut out = out.lock();
        for r in retriever.retrieve_many(chunk, top_k)? {
            write_result(&mut out, &r, global.json)?;
        }
        out.flush()?;
    }
    Ok(0)
}

/// `--text-file -`: one result per non-empty line of standard input, written
/// and flushed before the next line is read.
fn answer_stdin(retriever: &Retriever, top_k: usize, global: &GlobalArgs) -> anyhow::Result<u8> {
    let mut answered = 0usize;
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.map_err(|e| {
            error::input(anyhow::anyhow!(
                "standard input, line {}: cannot read: {e}",
                n + 1
            ))
        })?;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let r = retriever.retrieve(Query::text(line.to_string()), top_k)?;
        let out = std::io::stdout();
        let mut out = out.lock();
        write_result(&mut out, &r, global.json)?;
        out.flush()?;
        answered += 1;
    }
    if answered == 0 {
        return Err(error::input(anyhow::anyhow!(
            "standard input held no non-empty line to query"
        )));
    }
    Ok(0)
}

fn write_result(out: &mut impl Write, r: &Retrieved, json: bool) -> anyhow::Result<()> {
    if json {
        writeln!(out, "{}", serde_json::to_string(r)?)?;
    } else {
        write!(out, "{}", human(r))?;
    }
    Ok(())
}
