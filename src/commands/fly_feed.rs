//! `fly --obstacle-feed FILE|-`: live obstacle positions (motion capture, a
//! tracker, a perception loop) read as JSON Lines from a file, a FIFO or
//! stdin on a thread of their own and published to the mission's live
//! obstacle source, stamped with the mission clock when they arrive. One
//! line per snapshot: `{"obstacles": [{"kind": "soft", "label": "human",
//! "pos": [x, y], "vel": [vx, vy], "radius": 0.25}, …]}` (vel optional). A
//! line that does not parse is reported and skipped; a feed that goes
//! silent lands the swarm (the mission's `max_obstacle_age_s`).

use crate::mission::obstacles::{FedObstacle, Live, ObstacleSnapshot, ObstacleSource};
use crate::scene::Scene;
use anyhow::Context;
use std::io::BufRead;
use std::path::Path;
use std::sync::{Arc, OnceLock};
use std::time::Instant;

/// How far a fed obstacle is carried along its velocity between lines (s).
const MAX_EXTRAPOLATION_S: f64 = 0.5;

/// Mission time for the feed: zero when the flight's runner starts.
#[derive(Debug, Clone, Default)]
pub struct FeedClock(Arc<OnceLock<Instant>>);

impl FeedClock {
    /// Mark mission time 0 (the runner starts now).
    pub fn start(&self) {
        let _ = self.0.set(Instant::now());
    }

    /// Mission time now (0 before the start).
    pub fn now_s(&self) -> f64 {
        self.0.get().map_or(0.0, |t| t.elapsed().as_secs_f64())
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    obstacles: Vec<FedObstacle>,
}

/// Parse one feed line.
pub fn parse_line(text: &str) -> Result<Vec<FedObstacle>, String> {
    let l: Line = serde_json::from_str(text).map_err(|e| e.to_string())?;
    for (i, o) in l.obstacles.iter().enumerate() {
        let finite = o.pos.iter().chain(&o.vel).all(|v| v.is_finite()) && o.radius.is_finite();
        if !finite || o.radius <= 0.0 {
            return Err(format!(
                "obstacles[{i}]: numbers must be finite and the radius > 0"
            ));
        }
    }
    Ok(l.obstacles)
}

/// Start reading the feed at `path` (None: no feed, the scene's scripted
/// paths fly).
pub fn start(
    path: Option<&Path>,
    scene: &Scene,
) -> anyhow::Result<Option<(FeedClock, Box<dyn ObstacleSource>)>> {
    let Some(path) = path else {
        return Ok(None);
    };
    let reader: Box<dyn BufRead + Send> = if path == Path::new("-") {
        Box::new(std::io::BufReader::new(std::io::stdin()))
    } else {
        let f = std::fs::File::open(path).map_err(|e| {
            crate::error::input(anyhow::anyhow!("{}: cannot open: {e}", path.display()))
        })?;
        Box::new(std::io::BufReader::new(f))
    };
    let (feed, live) = Live::new(scene, MAX_EXTRAPOLATION_S);
    let clock = FeedClock::default();
    let c = clock.clone();
    let shown = path.display().to_string();
    std::thread::Builder::new()
        .name("obstacle-feed".into())
        .spawn(move || {
            for (n, line) in reader.lines().enumerate() {
                let Ok(line) = line else { return };
                if line.trim().is_empty() {
                    continue;
                }
                match parse_line(&line) {
                    Ok(obstacles) => {
                        feed.publish(ObstacleSnapshot {
                            t_s: c.now_s(),
                            obstacles: obstacles.iter().map(FedObstacle::view).collect(),
                        });
                    }
                    Err(e) => eprintln!("warning: {shown}:{}: skipped: {e}", n + 1),
                }
            }
        })
        .context("starting the obstacle-feed reader")?;
    Ok(Some((clock, Box::new(live))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_parse_or_say_why_not() {
        let ok = parse_line(r#"{"obstacles": [{"kind": "soft", "pos": [0.5, 1.0], "vel": [0.0, -0.5], "radius": 0.25}]}"#)
            .unwrap();
        assert_eq!(ok.len(), 1);
        assert_eq!(ok[0].vel, [0.0, -0.5]);
        assert!(parse_line(
            r#"{"obstacles": [{"kind": "soft", "pos": [0.5, 1.0], "radius": -1}]}"#
        )
        .unwrap_err()
        .contains("obstacles[0]"));
        assert!(parse_line("not json").is_err());
        assert!(parse_line(r#"{"obstacle": []}"#).is_err());
    }
}
