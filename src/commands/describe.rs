//! `describe --image IMG --start X,Y --goal X,Y`: perception only. Asks the
//! VLM, prints the points, the obstacles in arena metres with their kind, the
//! gate, the features and the description; `--write-scene FILE` saves what was
//! seen as a scene file. Also owns [`PerceptionFlags`], the flags every
//! command that perceives shares (`retrieve --image` flattens them). Glue
//! only: the work is in `crate::perception`.

use crate::cli::GlobalArgs;
use crate::error;
use crate::perception::{self, Crop, ObjectClass, PerceiveOptions, Perception, VlmConfig};
use anyhow::Context;
use serde_json::json;
use std::path::PathBuf;
use std::time::Duration;

/// The flags of every command that asks the VLM.
#[derive(Debug, Clone, clap::Args)]
pub struct PerceptionFlags {
    /// The VLM server's OpenAI-compatible base URL [default: $IMPEDANCEGPT_VLM_URL,
    /// else http://127.0.0.1:8000/v1]. The API key is read only from
    /// $IMPEDANCEGPT_VLM_API_KEY.
    #[arg(long, value_name = "URL")]
    pub vlm_url: Option<String>,
    /// The served model's name [default: asked from the server's /models].
    #[arg(long, value_name = "NAME")]
    pub vlm_model: Option<String>,
    /// Seconds to wait for one answer.
    #[arg(long, default_value_t = 120.0, value_name = "S")]
    pub vlm_timeout_s: f64,
    /// Retries on connection errors, timeouts, 408, 429 and 5xx.
    #[arg(long, default_value_t = 3, value_name = "N")]
    pub vlm_retries: u32,
    /// Give up on the whole perception step (every request, retry and wait
    /// together) after this many seconds.
    #[arg(long, default_value_t = 180.0, value_name = "S")]
    pub vlm_deadline_s: f64,
    /// Replace a class's prompt: `human=TEXT`, `stand=TEXT` or `gate=TEXT`
    /// (an empty TEXT skips the class). Repeatable.
    #[arg(long, value_name = "CLASS=TEXT")]
    pub prompt: Vec<String>,
    /// Image-to-arena calibration (docs/camera.md, examples/camera-ceiling.json) [default: the
    /// image spans the arena, its top-left corner at (min x, max y)].
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Use only this part of the image, in pixels: X,Y,W,H.
    #[arg(long, value_name = "X,Y,W,H")]
    pub crop: Option<Crop>,
    /// The arena rectangle in metres: MINX,MINY,MAXX,MAXY.
    #[arg(
        long,
        value_name = "MINX,MINY,MAXX,MAXY",
        default_value = "-1,-1,1,1",
        allow_hyphen_values = true
    )]
    pub arena: String,
    /// Follower drones in the written scene.
    #[arg(long, default_value_t = 2)]
    pub followers: u32,
    /// Gate width (m) when Molmo points only at the gate's centre.
    #[arg(long, default_value_t = 0.8, value_name = "M")]
    pub gate_width_m: f64,
}

impl PerceptionFlags {
    /// The options for `perceive`; bad flags are exit 2.
    pub fn options(
        &self,
        image: PathBuf,
        start: [f64; 2],
        goal: [f64; 2],
    ) -> anyhow::Result<PerceiveOptions> {
        let mut o = PerceiveOptions::new(image, start, goal);
        o.crop = self.crop;
        o.camera = self.camera.clone();
        let mut vlm = VlmConfig::from_env(self.vlm_url.clone());
        vlm.model = self.vlm_model.clone();
        if !(self.vlm_timeout_s.is_finite()
            && self.vlm_timeout_s > 0.0
            && self.vlm_timeout_s <= 86_400.0)
        {
            return Err(error::input(anyhow::anyhow!(
                "--vlm-timeout-s must be a positive number of seconds"
            )));
        }
        vlm.request_timeout = Duration::from_secs_f64(self.vlm_timeout_s);
        vlm.connect_timeout = vlm.connect_timeout.min(vlm.request_timeout);
        vlm.retries = self.vlm_retries;
        if !(self.vlm_deadline_s.is_finite()
            && self.vlm_deadline_s > 0.0
            && self.vlm_deadline_s <= 86_400.0)
        {
            return Err(error::input(anyhow::anyhow!(
                "--vlm-deadline-s must be a positive number of seconds"
            )));
        }
        vlm.deadline = Duration::from_secs_f64(self.vlm_deadline_s);
        o.vlm = vlm;
        for p in &self.prompt {
            let (name, text) = p.split_once('=').unwrap_or((p.as_str(), ""));
            let class = ObjectClass::from_name(name.trim()).ok_or_else(|| {
                error::input(anyhow::anyhow!(
                    "--prompt {p:?}: the class must be human, stand or gate"
                ))
            })?;
            o.prompts.set(class, text.to_string());
        }
        let a = parse_floats(&self.arena, 4, "--arena")?;
        o.setup.arena.min = [a[0], a[1]];
        o.setup.arena.max = [a[2], a[3]];
        o.setup.followers = self.followers;
        o.setup.gate_width_m = self.gate_width_m;
        o.setup.validate().map_err(|e| e.into_cli())?;
        Ok(o)
    }
}

/// `X,Y` → [x, y] (for `--start` / `--goal`).
pub fn parse_xy(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("expected X,Y in metres, found {s:?}"))?;
    match v.as_slice() {
        [x, y] if x.is_finite() && y.is_finite() => Ok([*x, *y]),
        _ => Err(format!("expected X,Y in metres, found {s:?}")),
    }
}

fn parse_floats(s: &str, n: usize, flag: &str) -> anyhow::Result<Vec<f64>> {
    let v: Option<Vec<f64>> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match v {
        Some(v) if v.len() == n => Ok(v),
        _ => Err(error::input(anyhow::anyhow!(
            "{flag} {s:?}: expected {n} comma-separated numbers"
        ))),
    }
}

#[derive(Debug, clap::Args)]
pub struct DescribeArgs {
    /// The ceiling-camera image (PNG or JPEG).
    #[arg(long, value_name = "IMG")]
    pub image: PathBuf,
    /// The leader's start, in arena metres.
    #[arg(long, value_name = "X,Y", value_parser = parse_xy, allow_hyphen_values = true)]
    pub start: [f64; 2],
    /// The leader's goal, in arena metres.
    #[arg(long, value_name = "X,Y", value_parser = parse_xy, allow_hyphen_values = true)]
    pub goal: [f64; 2],
    /// Write what was seen as a scene file (docs/scene.md).
    #[arg(long, value_name = "FILE")]
    pub write_scene: Option<PathBuf>,
    #[command(flatten)]
    pub perception: PerceptionFlags,
}

pub fn run(args: DescribeArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    let opts = args
        .perception
        .options(args.image.clone(), args.start, args.goal)?;
    let p = perception::perceive(&opts).map_err(|e| e.into_cli())?;
    if !global.quiet {
        for w in &p.warnings {
            eprintln!("warning: {w}");
        }
    }
    if let Some(path) = &args.write_scene {
        let text = serde_json::to_string_pretty(&p.scene)?;
        std::fs::write(path, text + "\n")
            .map_err(error::input)
            .with_context(|| format!("writing the scene to {}", path.display()))?;
    }
    if global.json {
        println!(
            "{}",
            serde_json::to_string(&describe_json(&p, args.write_scene.as_ref()))?
        );
    } else {
        print!("{}", human(&p, args.write_scene.as_ref()));
    }
    Ok(0)
}

/// The JSON of `describe`.
pub fn describe_json(p: &Perception, written: Option<&PathBuf>) -> serde_json::Value {
    json!({
        "model": p.model,
        "image": p.image,
        "answers": p.answers,
        "points": p.points,
        "obstacles": p.obstacles,
        "gate": p.gate,
        "features": p.features,
        "description": p.description,
        "observed": perception::observed(p),
        "warnings": p.warnings,
        "scene_file": written.map(|w| w.display().to_string()),
    })
}

fn human(p: &Perception, written: Option<&PathBuf>) -> String {
    use std::fmt::Write;
    let g = &p.image;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "image:       {}x{} px, sent {}x{} px (crop {},{} {}x{}), model {}",
        g.original_px[0],
        g.original_px[1],
        g.sent_px[0],
        g.sent_px[1],
        g.crop.x_px,
        g.crop.y_px,
        g.crop.width_px,
        g.crop.height_px,
        p.model
    );
    for a in &p.answers {
        let pts: Vec<String> = p
            .points
            .iter()
            .filter(|q| q.class == a.class)
            .map(|q| format!("({:.1}%, {:.1}%)", q.image.x_pct, q.image.y_pct))
            .collect();
        let _ = writeln!(
            s,
            "{:<12} {} point(s) {}  [{}]",
            format!("{}:", a.class.name()),
            pts.len(),
            pts.join(" "),
            a.prompt
        );
    }
    let _ = writeln!(
        s,
        "obstacles:{}",
        if p.obstacles.is_empty() {
            "   none"
        } else {
            ""
        }
    );
    for o in &p.obstacles {
        let _ = writeln!(
            s,
            "  {:<4} {:<18} ({:+.2}, {:+.2}) m, radius {:.2} m",
            o.kind, o.label, o.pos[0], o.pos[1], o.radius
        );
    }
    match &p.gate {
        Some(gate) => {
            let [a, b] = gate.posts;
            let _ = writeln!(
                s,
                "gate:        posts ({:+.2}, {:+.2}) and ({:+.2}, {:+.2}) m",
                a[0], a[1], b[0], b[1]
            );
        }
        None => {
            let _ = writeln!(s, "gate:        none seen");
        }
    }
    let f = &p.features;
    let kind = f
        .kind
        .map(|k| k.to_string())
        .unwrap_or_else(|| "none".into());
    let sp = |v: Option<crate::describe::Spacing>| match v {
        Some(crate::describe::Spacing::Close) => "close",
        Some(crate::describe::Spacing::Wide) => "wide",
        None => "-",
    };
    let _ = writeln!(
        s,
        "features:    kind {kind}, {} before the gate (spacing {}), {} after (spacing {}), moving {}",
        f.before_gate, sp(f.spacing_before), f.after_gate, sp(f.spacing_after), f.moving
    );
    let _ = writeln!(s, "description: {}", p.description);
    if let Some(w) = written {
        let _ = writeln!(s, "scene:       written to {}", w.display());
    }
    s
}
