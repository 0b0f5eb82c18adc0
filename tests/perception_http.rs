//! Perception against a real HTTP server on loopback (wiremock): every Molmo
//! answer format, retries (503 then success, 500 once), refusals that must not
//! be retried (401, 400), a hang cut by the timeout, malformed JSON, a
//! truncated answer; the requests are checked too. Then the binary end to end
//! (`describe --image` against the mock) for exit codes 0, 2 and 3.

use image::{ImageFormat, Rgb, RgbImage};
use impedancegpt::params::{ObstacleKind, SceneKind};
use impedancegpt::perception::{
    perceive_async, ApiKey, ObjectClass, PerceiveOptions, PerceptionError, VlmError,
};
use impedancegpt::scene::Scene;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;
use wiremock::matchers::{body_string_contains, method, path};
use wiremock::{Mock, MockServer, Request, ResponseTemplate};

const KEY: &str = "test-key-5f2a";
const MODEL: &str = "allenai/Molmo-7B-O-0924";

fn write_image(dir: &Path, name: &str, w: u32, h: u32, format: ImageFormat) -> PathBuf {
    let img = RgbImage::from_fn(w, h, |x, y| Rgb([(x % 256) as u8, (y % 256) as u8, 90]));
    let p = dir.join(name);
    img.save_with_format(&p, format).unwrap();
    p
}

fn completion(text: &str, finish: &str) -> Value {
    json!({
        "id": "cmpl-1", "object": "chat.completion", "model": MODEL,
        "choices": [{ "index": 0, "message": { "role": "assistant", "content": text },
                      "finish_reason": finish }],
        "usage": { "prompt_tokens": 700, "completion_tokens": 40, "total_tokens": 740 }
    })
}

async fn mount_models(server: &MockServer) {
    Mock::given(method("GET"))
        .and(path("/v1/models"))
        .respond_with(ResponseTemplate::new(200).set_body_json(json!({
            "object": "list",
            "data": [{ "id": "some-other-model", "object": "model" }, { "id": MODEL, "object": "model" }]
        })))
        .mount(server)
        .await;
}

/// Answer each class's prompt with `answers[class]`.
async fn mount_answers(server: &MockServer, answers: [(&str, &str, &str); 3]) {
    for (needle, text, finish) in answers {
        Mock::given(method("POST"))
            .and(path("/v1/chat/completions"))
            .and(body_string_contains(needle))
            .respond_with(ResponseTemplate::new(200).set_body_json(completion(text, finish)))
            .mount(server)
            .await;
    }
}

fn options(server: &MockServer, image: PathBuf) -> PerceiveOptions {
    let mut o = PerceiveOptions::new(image, [-0.9, 0.0], [0.9, 0.0]);
    o.vlm.url = format!("{}/v1", server.uri());
    o.vlm.api_key = Some(ApiKey::new(KEY));
    o.vlm.backoff_base = Duration::from_millis(5);
    o.vlm.backoff_max = Duration::from_millis(20);
    o.vlm.request_timeout = Duration::from_secs(10);
    o
}

async fn chat_requests(server: &MockServer) -> Vec<Request> {
    server
        .received_requests()
        .await
        .unwrap()
        .into_iter()
        .filter(|r| r.url.path() == "/v1/chat/completions")
        .collect()
}

const HUMANS_V1: &str =
    r#" <points x1="25.0" y1="50.0" x2="40.0" y2="52.0" alt="human">human</points>"#;
const STANDS_COUNTING: &str = r#"Counting the <points x1="75.0" y1="30.0" x2="75.2" y2="30.1" alt="cylindrical stand">cylindrical stand</points> shows a total of 2."#;
const GATE_MOLMO2: &str =
    r#"<points coords="1 1 500 200 2 500 800" alt="gate post">gate post</points>"#;

#[tokio::test]
async fn every_format_and_the_requests_are_right() {
    let server = MockServer::start().await;
    mount_models(&server).await;
    mount_answers(
        &server,
        [
            ("human", HUMANS_V1, "stop"),
            ("stand", STANDS_COUNTING, "stop"),
            ("gate", GATE_MOLMO2, "stop"),
        ],
    )
    .await;
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "arena.jpg", 1920, 1080, ImageFormat::Jpeg);
    let p = perceive_async(&options(&server, img)).await.unwrap();

    assert_eq!(p.model, MODEL);
    assert_eq!(p.image.sent_px, [1008, 567]);
    let soft: Vec<_> = p
        .obstacles
        .iter()
        .filter(|o| o.kind == ObstacleKind::Soft)
        .collect();
    let hard: Vec<_> = p
        .obstacles
        .iter()
        .filter(|o| o.kind == ObstacleKind::Hard)
        .collect();
    assert_eq!((soft.len(), hard.len()), (2, 1), "{:?}", p.obstacles);
    assert!((soft[0].pos[0] + 0.5).abs() < 1e-9 && soft[0].pos[1].abs() < 1e-9);
    assert!((hard[0].pos[0] - 0.5).abs() < 1e-9 && (hard[0].pos[1] - 0.4).abs() < 1e-9);
    let gate = p.gate.clone().unwrap();
    assert!((gate.posts[0][1] - 0.6).abs() < 1e-9 && (gate.posts[1][1] + 0.6).abs() < 1e-9);
    assert_eq!(p.features.kind, Some(SceneKind::Mixed));
    assert_eq!((p.features.before_gate, p.features.after_gate), (2, 1));
    // The counting sentence said 2 but one of its points is a duplicate.
    assert!(
        p.warnings.iter().any(|w| w.contains("says 2")),
        "{:?}",
        p.warnings
    );
    assert!(p.scene.validate().is_ok());
    let observed = impedancegpt::perception::observed(&p);
    assert_eq!(observed.features, p.features);
    assert_eq!(observed.obstacles.len(), 3);
    let v = serde_json::to_value(&observed).unwrap();
    assert_eq!(v["kind"], "mixed");
    assert_eq!(v["obstacles"].as_array().unwrap().len(), 3);

    let reqs = chat_requests(&server).await;
    assert_eq!(reqs.len(), 3, "one request per class");
    let mut classes_seen = Vec::new();
    for r in &reqs {
        assert_eq!(
            r.headers.get("authorization").unwrap().to_str().unwrap(),
            format!("Bearer {KEY}")
        );
        let raw = String::from_utf8_lossy(&r.body);
        assert!(!raw.contains(KEY), "the key must travel only in the header");
        assert!(!r.url.as_str().contains(KEY));
        let body: Value = r.body_json().unwrap();
        assert_eq!(body["model"], MODEL);
        assert_eq!(body["temperature"], 0);
        assert!(body["max_tokens"].as_u64().unwrap() > 0);
        let messages = body["messages"].as_array().unwrap();
        assert_eq!(messages.len(), 1, "one user message, no system message");
        assert_eq!(messages[0]["role"], "user");
        let content = messages[0]["content"].as_array().unwrap();
        let text: Vec<&str> = content
            .iter()
            .filter(|c| c["type"] == "text")
            .map(|c| c["text"].as_str().unwrap())
            .collect();
        let urls: Vec<&str> = content
            .iter()
            .filter(|c| c["type"] == "image_url")
            .map(|c| c["image_url"]["url"].as_str().unwrap())
            .collect();
        assert_eq!((text.len(), urls.len()), (1, 1));
        assert!(
            urls[0].starts_with("data:image/jpeg;base64,"),
            "{}",
            &urls[0][..40]
        );
        let named: Vec<ObjectClass> = ObjectClass::ALL
            .into_iter()
            .filter(|c| text[0].to_lowercase().contains(c.name()))
            .collect();
        assert_eq!(
            named.len(),
            1,
            "prompt {:?} must name exactly one class",
            text[0]
        );
        classes_seen.push(named[0]);
    }
    classes_seen.sort_by_key(|c| c.name());
    assert_eq!(
        classes_seen,
        vec![ObjectClass::Gate, ObjectClass::Human, ObjectClass::Stand]
    );
}

#[tokio::test]
async fn retries_503_then_succeeds_and_reads_a_truncated_answer() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(503).insert_header("Retry-After", "0").set_body_json(
            json!({"object": "error", "message": "Service Unavailable", "type": "ServiceUnavailableError", "code": 503}),
        ))
        .up_to_n_times(1)
        .with_priority(1)
        .mount(&server)
        .await;
    let truncated = r#"<points x1="10" y1="50" x2="30" y2="50" x3="60" y3="5"#;
    mount_answers(
        &server,
        [
            ("human", truncated, "length"),
            ("stand", "There are none.", "stop"),
            ("gate", "There are none.", "stop"),
        ],
    )
    .await;
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "a.png", 64, 64, ImageFormat::Png);
    let mut o = options(&server, img);
    o.vlm.model = Some("molmo".into());
    let p = perceive_async(&o).await.unwrap();
    assert_eq!(
        p.obstacles.len(),
        2,
        "the complete points of the cut-off answer"
    );
    assert!(
        p.warnings.iter().any(|w| w.contains("cut off")),
        "{:?}",
        p.warnings
    );
    assert_eq!(
        chat_requests(&server).await.len(),
        4,
        "three classes plus one retry"
    );
    // The model was given: no discovery request.
    assert!(server
        .received_requests()
        .await
        .unwrap()
        .iter()
        .all(|r| r.url.path() != "/v1/models"));
}

/// A server of this test's own, not one from wiremock's pool: a request
/// count must not see a request that another test's client sent late.
async fn own_server() -> MockServer {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    MockServer::builder().listener(listener).start().await
}

async fn failing(status: u16, body: Value) -> (PerceptionError, usize) {
    let server = own_server().await;
    mount_models(&server).await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(status).set_body_json(body))
        .mount(&server)
        .await;
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "a.png", 32, 32, ImageFormat::Png);
    let mut o = options(&server, img);
    o.prompts.set(ObjectClass::Stand, String::new());
    o.prompts.set(ObjectClass::Gate, String::new());
    let e = perceive_async(&o).await.unwrap_err();
    (e, chat_requests(&server).await.len())
}

#[tokio::test]
async fn auth_refusal_is_not_retried_and_says_what_to_check() {
    let (e, n) = failing(
        401,
        json!({"error": {"message": "Unauthorized", "type": "invalid_request_error"}}),
    )
    .await;
    assert_eq!(n, 1, "{e}");
    assert_eq!(e.class(), impedancegpt::error::ErrorClass::External);
    let line = e.to_string();
    assert!(
        line.contains("HTTP 401")
            && line.contains("IMPEDANCEGPT_VLM_API_KEY")
            && line.contains("/v1/chat/completions"),
        "{line}"
    );
    assert!(!line.contains(KEY) && !line.contains('\n'));
    let (e, n) = failing(
        400,
        json!({"object": "error", "message": "too many images", "code": 400}),
    )
    .await;
    assert_eq!(n, 1, "{e}");
    assert!(e.to_string().contains("too many images"));
}

#[tokio::test]
async fn plain_500_is_retried_once() {
    let (e, n) = failing(
        500,
        json!({"object": "error", "message": "boom", "code": 500}),
    )
    .await;
    assert_eq!(n, 2, "{e}");
    assert!(
        matches!(
            e,
            PerceptionError::Vlm(VlmError::Status {
                status: 500,
                attempts: 2,
                ..
            })
        ),
        "{e}"
    );
}

#[tokio::test]
async fn a_hang_times_out() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(
            ResponseTemplate::new(200)
                .set_body_json(completion("x", "stop"))
                .set_delay(Duration::from_secs(30)),
        )
        .mount(&server)
        .await;
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "a.png", 32, 32, ImageFormat::Png);
    let mut o = options(&server, img);
    o.vlm.model = Some(MODEL.into());
    o.vlm.request_timeout = Duration::from_millis(200);
    o.vlm.retries = 1;
    let e = perceive_async(&o).await.unwrap_err();
    assert!(
        matches!(
            e,
            PerceptionError::Vlm(VlmError::Timeout { attempts: 2, .. })
        ),
        "{e}"
    );
    assert!(e.to_string().contains("--vlm-timeout-s"));
}

#[tokio::test]
async fn malformed_json_is_an_external_failure() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(
            ResponseTemplate::new(200).set_body_raw("{\"choices\": [ {\"mess", "application/json"),
        )
        .mount(&server)
        .await;
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "a.png", 32, 32, ImageFormat::Png);
    let mut o = options(&server, img);
    o.vlm.model = Some(MODEL.into());
    let e = perceive_async(&o).await.unwrap_err();
    assert!(
        matches!(e, PerceptionError::Vlm(VlmError::BadReply { .. })),
        "{e}"
    );
    assert_eq!(e.class(), impedancegpt::error::ErrorClass::External);
}

// ---- the binary, end to end ----

fn describe(args: &[&str], url: &str) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_impedancegpt"))
        .arg("describe")
        .args(args)
        .args([
            "--vlm-url",
            url,
            "--vlm-retries",
            "1",
            "--vlm-timeout-s",
            "10",
        ])
        .env("IMPEDANCEGPT_VLM_API_KEY", KEY)
        .env_remove("IMPEDANCEGPT_VLM_URL")
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

async fn run_describe(args: Vec<String>, url: String) -> (i32, String, String) {
    tokio::task::spawn_blocking(move || {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        describe(&a, &url)
    })
    .await
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn binary_exit_codes_0_2_3() {
    let server = MockServer::start().await;
    mount_models(&server).await;
    mount_answers(
        &server,
        [
            ("human", HUMANS_V1, "stop"),
            ("stand", STANDS_COUNTING, "stop"),
            ("gate", GATE_MOLMO2, "stop"),
        ],
    )
    .await;
    let url = format!("{}/v1", server.uri());
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "arena.png", 400, 300, ImageFormat::Png);
    let scene_out = dir.path().join("seen.json");
    let s = |v: &str| v.to_string();
    let base = vec![
        s("--image"),
        img.display().to_string(),
        s("--start"),
        s("-0.9,0"),
        s("--goal"),
        s("0.9,0"),
    ];

    // 0: JSON on stdout, and a valid scene file written.
    let mut ok = base.clone();
    ok.extend([
        s("--json"),
        s("--write-scene"),
        scene_out.display().to_string(),
    ]);
    let (code, out, err) = run_describe(ok, url.clone()).await;
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["observed"]["kind"], "mixed");
    assert_eq!(v["obstacles"].as_array().unwrap().len(), 3);
    assert!(v["description"].as_str().unwrap().len() > 10);
    assert!(!out.contains(KEY) && !err.contains(KEY));
    let scene = Scene::load(&scene_out).unwrap();
    assert_eq!(scene.obstacles.len(), 3);
    assert!(scene.gate.is_some());

    // 0: human text too.
    let (code, out, _) = run_describe(base.clone(), url.clone()).await;
    assert_eq!(code, 0);
    assert!(
        out.contains("description:") && out.contains("cylindrical stand"),
        "{out}"
    );

    // 2: not an image; start outside the arena; a bad camera file.
    let fake = dir.path().join("notes.png");
    std::fs::write(&fake, "hello").unwrap();
    let mut bad = base.clone();
    bad[1] = fake.display().to_string();
    let (code, _, err) = run_describe(bad, url.clone()).await;
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("notes.png") && err.contains("not a PNG or JPEG"),
        "{err}"
    );
    let mut outside = base.clone();
    outside[3] = s("-3,0");
    let (code, _, err) = run_describe(outside, url.clone()).await;
    assert_eq!(code, 2, "{err}");
    let cam = dir.path().join("cam.json");
    std::fs::write(&cam, r#"{"version": 1, "image_size": [400, 300]}"#).unwrap();
    let mut with_cam = base.clone();
    with_cam.extend([s("--camera"), cam.display().to_string()]);
    let (code, _, err) = run_describe(with_cam, url.clone()).await;
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cam.json"), "{err}");

    // 3: the key is refused.
    let refusing = MockServer::start().await;
    Mock::given(method("GET"))
        .respond_with(
            ResponseTemplate::new(401).set_body_json(json!({"error": {"message": "Unauthorized"}})),
        )
        .mount(&refusing)
        .await;
    let (code, _, err) = run_describe(base.clone(), format!("{}/v1", refusing.uri())).await;
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("401") && !err.contains(KEY), "{err}");

    // 3: nothing listens.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let (code, _, err) = run_describe(base.clone(), format!("http://127.0.0.1:{port}/v1")).await;
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("unreachable"), "{err}");
}

// ---- retrieve --image: perception feeding retrieval ----

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retrieve_image_carries_observed_and_gives_mixed_scenes_soft_params() {
    let server = MockServer::start().await;
    mount_models(&server).await;
    mount_answers(
        &server,
        [
            ("human", HUMANS_V1, "stop"),
            ("stand", STANDS_COUNTING, "stop"),
            ("gate", GATE_MOLMO2, "stop"),
        ],
    )
    .await;
    let url = format!("{}/v1", server.uri());
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "arena.jpg", 640, 480, ImageFormat::Jpeg);
    let img = img.display().to_string();
    let out = tokio::task::spawn_blocking(move || {
        Command::new(env!("CARGO_BIN_EXE_impedancegpt"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args([
                "retrieve", "--image", &img, "--start", "-0.9,0", "--goal", "0.9,0",
            ])
            .args(["--vlm-url", &url, "--vlm-retries", "1", "--json"])
            .env("IMPEDANCEGPT_VLM_API_KEY", KEY)
            .output()
            .unwrap()
    })
    .await
    .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["observed"]["kind"], "mixed");
    assert_eq!(v["observed"]["obstacles"].as_array().unwrap().len(), 3);
    assert!(v["description"].as_str().unwrap().contains("mixed"));
    // Humans and stands together: the safe, soft parameters.
    let p = &v["params"];
    assert!(p["mass"].as_f64().unwrap() >= 3.0, "{p}");
    assert!(p["stiffness"].as_f64().unwrap() <= 0.9, "{p}");
    assert!(!err.contains(KEY));
}

/// `fly --image` goes through perception and retrieval exactly as
/// `retrieve --image` does, then flies what was seen (here on the
/// simulator: a person near the top wall, a stand near the bottom, no gate).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fly_image_perceives_and_retrieves_as_retrieve_image_does() {
    let server = MockServer::start().await;
    mount_models(&server).await;
    mount_answers(
        &server,
        [
            (
                "human",
                r#" <points x1="50.0" y1="12.0" alt="human">human</points>"#,
                "stop",
            ),
            (
                "stand",
                r#" <points x1="75.0" y1="85.0" alt="stand">stand</points>"#,
                "stop",
            ),
            ("gate", "There are none.", "stop"),
        ],
    )
    .await;
    let url = format!("{}/v1", server.uri());
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "arena.png", 640, 480, ImageFormat::Png);
    let img = img.display().to_string();
    let out_dir = dir.path().join("fly").display().to_string();
    let common = vec![
        "--image".to_string(),
        img,
        "--start".into(),
        "-1.5,0".into(),
        "--goal".into(),
        "1.5,0".into(),
        "--arena".into(),
        "-2,-2,2,2".into(),
        "--vlm-url".into(),
        url,
        "--vlm-retries".into(),
        "1".into(),
        "--json".into(),
    ];
    let run = |cmd: Vec<String>| {
        Command::new(env!("CARGO_BIN_EXE_impedancegpt"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(cmd)
            .env("IMPEDANCEGPT_VLM_API_KEY", KEY)
            .output()
            .unwrap()
    };
    let (c1, c2) = (common.clone(), common);
    let (retrieved, flown) = tokio::task::spawn_blocking(move || {
        let mut r = vec!["retrieve".to_string()];
        r.extend(c1);
        let mut f: Vec<String> = ["fly", "--sim", "--fast", "--no-plots", "--out", &out_dir]
            .iter()
            .map(|s| s.to_string())
            .collect();
        f.extend(c2);
        (run(r), run(f))
    })
    .await
    .unwrap();
    assert_eq!(
        retrieved.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&retrieved.stderr)
    );
    assert_eq!(
        flown.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&flown.stderr)
    );
    let r: Value = serde_json::from_slice(&retrieved.stdout).unwrap();
    let f: Value = serde_json::from_slice(&flown.stdout).unwrap();
    for k in ["description", "observed", "scenario", "params", "distance"] {
        assert_eq!(f["retrieval"][k], r[k], "{k}");
    }
    assert_eq!(r["observed"]["kind"], "mixed");
    assert_eq!(f["reached_goal"], true);
    assert_eq!(f["collisions"], 0);
    // Six chat requests: three per command.
    assert_eq!(chat_requests(&server).await.len(), 6);
}

#[tokio::test]
async fn an_oversized_reply_is_refused_without_reading_it_whole() {
    let server = MockServer::start().await;
    mount_models(&server).await;
    // 3 MB of an answer: three times the cap, a thousand times a real one.
    let huge = "x".repeat(3 << 20);
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_string(huge))
        .mount(&server)
        .await;
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "a.png", 64, 64, ImageFormat::Png);
    let err = perceive_async(&options(&server, img)).await.unwrap_err();
    assert!(
        matches!(err, PerceptionError::Vlm(VlmError::TooLarge { .. })),
        "{err}"
    );
    assert!(err.to_string().contains("bytes"), "{err}");
    assert_eq!(err.class(), impedancegpt::error::ErrorClass::External);
    // Not retried: a faulty server, not a blip (at most one request per
    // class, the classes asked side by side).
    assert!(chat_requests(&server).await.len() <= 3);
}

#[tokio::test]
async fn one_deadline_bounds_the_whole_perception_step() {
    let server = MockServer::start().await;
    mount_models(&server).await;
    // Accepts the request and sits on it far longer than the deadline.
    Mock::given(method("POST"))
        .respond_with(
            ResponseTemplate::new(200)
                .set_body_json(completion("There are none.", "stop"))
                .set_delay(Duration::from_secs(30)),
        )
        .mount(&server)
        .await;
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "a.png", 64, 64, ImageFormat::Png);
    let mut o = options(&server, img);
    o.vlm.request_timeout = Duration::from_secs(20);
    o.vlm.deadline = Duration::from_millis(800);
    let t = std::time::Instant::now();
    let err = perceive_async(&o).await.unwrap_err();
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    assert!(
        matches!(err, PerceptionError::Vlm(VlmError::Deadline { .. })),
        "{err}"
    );
    assert!(
        err.to_string().contains("gave up after 0."),
        "says how long: {err}"
    );
    assert_eq!(err.class(), impedancegpt::error::ErrorClass::External);
}
