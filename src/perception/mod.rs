//! Perception: a ceiling-camera image → obstacles in arena metres → a scene.
//! Molmo only *points* (one request per object class, run concurrently);
//! counting, before/after the gate and spacing are computed from geometry by
//! `crate::describe`. Owns the order of the steps and the errors' exit
//! classes:
//!
//! - `image`: read, check, crop, downscale, encode (exit 2 when refused)
//! - `molmo`: the HTTP client (exit 3 when the server fails)
//! - `points`: the answer parser (total: never fails)
//! - `camera`: image percent → arena metres (exit 2 for a bad camera file)
//! - `assemble`: points → obstacles, gate, scene, features (pure)
//!
//! The network and the image file are its only I/O; it prints nothing
//! (warnings are returned in [`Perception::warnings`]).

pub mod assemble;
pub mod camera;
pub mod image;
pub mod molmo;
pub mod points;

pub use assemble::{assemble, ClassAnswer, Perception, SeenPoint};
pub use camera::{CameraError, CameraMap};
pub use image::{Crop, FrameGeometry, ImageError, PreparedImage};
pub use molmo::{ApiKey, MolmoClient, VlmAnswer, VlmConfig, VlmError};

use crate::error::{self, ErrorClass};
use crate::scene::Arena;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;

/// What Molmo is asked to point at, one request each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectClass {
    Human,
    Stand,
    Gate,
}

impl ObjectClass {
    pub const ALL: [ObjectClass; 3] = [ObjectClass::Human, ObjectClass::Stand, ObjectClass::Gate];

    /// The name used on the command line (`--prompt human=…`).
    pub fn name(self) -> &'static str {
        match self {
            ObjectClass::Human => "human",
            ObjectClass::Stand => "stand",
            ObjectClass::Gate => "gate",
        }
    }

    /// The obstacle label (scene files, descriptions).
    pub fn label(self) -> &'static str {
        match self {
            ObjectClass::Human => "human",
            ObjectClass::Stand => "cylindrical stand",
            ObjectClass::Gate => "gate",
        }
    }

    /// The default prompt: it names exactly this one class.
    pub fn default_prompt(self) -> &'static str {
        match self {
            ObjectClass::Human => "Point to each human.",
            ObjectClass::Stand => "Point to each cylindrical stand.",
            ObjectClass::Gate => "Point to each post of the gate.",
        }
    }

    pub fn from_name(s: &str) -> Option<ObjectClass> {
        ObjectClass::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// The prompt of each class (an empty prompt skips that class).
#[derive(Debug, Clone, PartialEq)]
pub struct Prompts(pub Vec<(ObjectClass, String)>);

impl Default for Prompts {
    fn default() -> Prompts {
        Prompts(
            ObjectClass::ALL
                .iter()
                .map(|c| (*c, c.default_prompt().to_string()))
                .collect(),
        )
    }
}

impl Prompts {
    /// Replace one class's prompt.
    pub fn set(&mut self, class: ObjectClass, prompt: String) {
        for (c, p) in &mut self.0 {
            if *c == class {
                *p = prompt.clone();
            }
        }
    }
}

/// The mission around what is seen: the scene's fixed parts and sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSetup {
    pub name: String,
    pub arena: Arena,
    pub altitude_m: f64,
    pub start: [f64; 2],
    pub goal: [f64; 2],
    pub followers: u32,
    pub human_radius_m: f64,
    pub stand_radius_m: f64,
    pub post_radius_m: f64,
    /// Distance between the posts when Molmo gives only the gate's centre.
    pub gate_width_m: f64,
    /// The requests' `max_tokens` (named in the truncation warning).
    pub max_tokens: u32,
}

impl SceneSetup {
    /// The paper's 2 × 2 m arena [-1, 1]², ceiling 2.5 m, two followers.
    pub fn new(start: [f64; 2], goal: [f64; 2]) -> SceneSetup {
        SceneSetup {
            name: "perceived".into(),
            arena: Arena {
                min: [-1.0, -1.0],
                max: [1.0, 1.0],
                ceiling: 2.5,
            },
            altitude_m: 1.0,
            start,
            goal,
            followers: 2,
            human_radius_m: 0.25,
            stand_radius_m: 0.10,
            post_radius_m: 0.05,
            gate_width_m: 0.8,
            max_tokens: 600,
        }
    }

    /// Everything that can be checked before asking the server.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        let bad = |m: String| Err(PerceptionError::Args(m));
        let a = &self.arena;
        let all = [
            a.min[0],
            a.min[1],
            a.max[0],
            a.max[1],
            a.ceiling,
            self.altitude_m,
        ];
        if all.iter().any(|v| !v.is_finite()) || a.max[0] <= a.min[0] || a.max[1] <= a.min[1] {
            return bad(format!(
                "--arena {:?}..{:?} is not a rectangle",
                a.min, a.max
            ));
        }
        for (flag, p) in [("--start", self.start), ("--goal", self.goal)] {
            let inside = p.iter().all(|v| v.is_finite())
                && (a.min[0]..=a.max[0]).contains(&p[0])
                && (a.min[1]..=a.max[1]).contains(&p[1]);
            if !inside {
                return bad(format!(
                    "{flag} {},{} is outside the arena [{}, {}] x [{}, {}]",
                    p[0], p[1], a.min[0], a.max[0], a.min[1], a.max[1]
                ));
            }
        }
        if (self.start[0] - self.goal[0]).hypot(self.start[1] - self.goal[1]) < 1e-6 {
            return bad("--start and --goal are the same point".into());
        }
        let sizes = [
            self.human_radius_m,
            self.stand_radius_m,
            self.post_radius_m,
            self.gate_width_m,
        ];
        if sizes.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return bad("obstacle radii and the gate width must be > 0".into());
        }
        if self.altitude_m <= 0.0 || self.altitude_m >= a.ceiling {
            return bad(format!(
                "altitude {} must be above 0 and below the ceiling {}",
                self.altitude_m, a.ceiling
            ));
        }
        Ok(())
    }
}

/// Everything `perceive` needs.
#[derive(Debug, Clone)]
pub struct PerceiveOptions {
    pub image: PathBuf,
    pub crop: Option<Crop>,
    /// `--camera FILE`; None: the (cropped) image spans the arena.
    pub camera: Option<PathBuf>,
    pub vlm: VlmConfig,
    pub prompts: Prompts,
    pub setup: SceneSetup,
}

impl PerceiveOptions {
    /// Defaults everywhere; the server from the environment.
    pub fn new(image: impl Into<PathBuf>, start: [f64; 2], goal: [f64; 2]) -> PerceiveOptions {
        let image = image.into();
        let mut setup = SceneSetup::new(start, goal);
        if let Some(stem) = image.file_stem().and_then(|s| s.to_str()) {
            setup.name = format!("perceived-{stem}");
        }
        PerceiveOptions {
            image,
            crop: None,
            camera: None,
            vlm: VlmConfig::from_env(None),
            prompts: Prompts::default(),
            setup,
        }
    }
}

/// Why perception failed; [`PerceptionError::class`] gives the exit code.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    /// Displayed whole (path and reason), so it has no separate source.
    #[error("{path}: {reason}")]
    Image { path: String, reason: ImageError },
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("{0}")]
    Args(String),
    #[error(transparent)]
    Vlm(#[from] VlmError),
}

impl PerceptionError {
    /// Exit 3 for a server that failed, exit 2 for everything the user can fix here.
    pub fn class(&self) -> ErrorClass {
        match self {
            PerceptionError::Vlm(VlmError::BadUrl { .. }) => ErrorClass::Input,
            PerceptionError::Vlm(_) => ErrorClass::External,
            _ => ErrorClass::Input,
        }
    }

    /// Wrap for the command layer, with its exit class.
    pub fn into_cli(self) -> anyhow::Error {
        match self.class() {
            ErrorClass::External => error::external(self),
            ErrorClass::MissionFailed => error::mission_failed(self),
            ErrorClass::Input => error::input(self),
        }
    }
}

/// Read the image, ask the server about each class, build the scene.
/// Blocking; runs its own single-threaded async runtime (on a helper thread
/// when called from inside another runtime).
pub fn perceive(opts: &PerceiveOptions) -> Result<Perception, PerceptionError> {
    let run = || -> Result<Perception, PerceptionError> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| PerceptionError::Args(format!("cannot start the HTTP runtime: {e}")))?;
        rt.block_on(perceive_async(opts))
    };
    if tokio::runtime::Handle::try_current().is_ok() {
        std::thread::scope(|s| s.spawn(run).join()).unwrap_or_else(|_| {
            Err(PerceptionError::Args(
                "the perception thread panicked".into(),
            ))
        })
    } else {
        run()
    }
}

/// [`perceive`] for callers already inside a tokio runtime.
pub async fn perceive_async(opts: &PerceiveOptions) -> Result<Perception, PerceptionError> {
    let mut setup = opts.setup.clone();
    setup.max_tokens = opts.vlm.max_tokens;
    setup.validate()?;
    let camera = match &opts.camera {
        Some(path) => CameraMap::load(path)?,
        None => CameraMap::spanning(setup.arena.min, setup.arena.max),
    };
    let shown = opts.image.display().to_string();
    let image =
        image::load_image(&opts.image, opts.crop).map_err(|reason| PerceptionError::Image {
            path: shown.clone(),
            reason,
        })?;
    camera
        .check_frame(&image.geometry)
        .map_err(|m| PerceptionError::Args(format!("{shown}: {m}")))?;
    let started = std::time::Instant::now();
    let asked = tokio::time::timeout(opts.vlm.deadline, ask_all(opts, image.data_url));
    let (model, answers) = asked.await.map_err(|_| VlmError::Deadline {
        url: opts.vlm.url.clone(),
        spent_s: started.elapsed().as_secs_f64(),
    })??;
    assemble(&model, image.geometry, &camera, &setup, answers)
}

/// Every class's question to the server, side by side: the model's name
/// and the answers.
async fn ask_all(
    opts: &PerceiveOptions,
    data_url: String,
) -> Result<(String, Vec<ClassAnswer>), PerceptionError> {
    let client = Arc::new(MolmoClient::new(opts.vlm.clone())?);
    let model = Arc::new(client.model().await?);
    let data_url = Arc::new(data_url);
    let mut tasks = tokio::task::JoinSet::new();
    let prompts: Vec<(ObjectClass, String)> = opts
        .prompts
        .0
        .iter()
        .filter(|(_, p)| !p.trim().is_empty())
        .cloned()
        .collect();
    for (i, (_, prompt)) in prompts.iter().enumerate() {
        let (client, model, data_url, prompt) = (
            client.clone(),
            model.clone(),
            data_url.clone(),
            prompt.clone(),
        );
        tasks.spawn(async move { (i, client.ask(&model, &prompt, &data_url).await) });
    }
    let mut replies: Vec<Option<VlmAnswer>> = vec![None; prompts.len()];
    while let Some(joined) = tasks.join_next().await {
        let (i, reply) =
            joined.map_err(|e| PerceptionError::Args(format!("a VLM request task failed: {e}")))?;
        if let Some(slot) = replies.get_mut(i) {
            *slot = Some(reply?);
        }
    }
    let answers = prompts
        .into_iter()
        .zip(replies)
        .filter_map(|((class, prompt), reply)| {
            reply.map(|r| ClassAnswer {
                class,
                prompt,
                answer: r.text,
                finish_reason: r.finish_reason,
            })
        })
        .collect();
    Ok(((*model).clone(), answers))
}

/// What perception saw, as the `observed` part of a retrieval (docs/json.md):
/// its features and obstacles.
pub fn observed(p: &Perception) -> crate::describe::Observed {
    crate::describe::Observed::new(p.features, &p.obstacles)
}
