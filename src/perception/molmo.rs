//! The VLM over HTTP: an OpenAI-compatible `chat/completions` client for a
//! Molmo server (vLLM). One user message per request, holding the prompt and
//! the image as a base64 data URL; no system message; temperature 0. Owns
//! model discovery (`GET {url}/models`), timeouts, retries with exponential
//! backoff and jitter (connection errors, timeouts, 408, 429, 5xx; honours
//! `Retry-After`; at most one retry on a plain 500; never on other 4xx), both
//! vLLM error shapes, and turning failures into one-line errors that say what
//! to check. The API key comes only from `IMPEDANCEGPT_VLM_API_KEY`, goes only
//! into the `Authorization` header, and is never printed (its Debug redacts
//! it). This module must not parse points or know what the image shows.

use rand::Rng;
use serde::Deserialize;
use serde_json::json;
use std::time::Duration;

/// The environment variable holding the server's base URL.
pub const URL_ENV: &str = "IMPEDANCEGPT_VLM_URL";
/// The environment variable holding the API key (the only place it is read).
pub const API_KEY_ENV: &str = "IMPEDANCEGPT_VLM_API_KEY";
/// The base URL when neither `--vlm-url` nor the environment gives one.
pub const DEFAULT_URL: &str = "http://127.0.0.1:8000/v1";
/// Longest wait a `Retry-After` header may ask for.
pub const MAX_RETRY_AFTER: Duration = Duration::from_secs(60);
/// The whole perception step's default deadline: three classes answered in
/// parallel take Molmo-7B 5–8 s on a GPU; 3 minutes leaves room for a cold
/// model and a retry, and is what an operator waits at most before the tool
/// says what went wrong.
pub const DEFAULT_DEADLINE: Duration = Duration::from_secs(180);
/// The most of a reply's body that is read (bytes): Molmo's answers and a
/// model list are a few kilobytes; a server sending more is faulty, and
/// reading it whole would cost memory without limit.
pub const MAX_REPLY_BYTES: usize = 1 << 20;

/// A bearer token. Debug and Display never show it.
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKey(String);

impl ApiKey {
    pub fn new(key: impl Into<String>) -> ApiKey {
        ApiKey(key.into())
    }
    /// The key from `IMPEDANCEGPT_VLM_API_KEY`, if set and not blank.
    pub fn from_env() -> Option<ApiKey> {
        std::env::var(API_KEY_ENV)
            .ok()
            .map(|k| k.trim().to_string())
            .filter(|k| !k.is_empty())
            .map(ApiKey)
    }
}

impl std::fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ApiKey(<redacted>)")
    }
}

/// How to reach the server and how patient to be.
#[derive(Debug, Clone)]
pub struct VlmConfig {
    /// Base URL, e.g. `http://127.0.0.1:8000/v1`.
    pub url: String,
    /// The served model's name; None: ask `GET {url}/models`.
    pub model: Option<String>,
    pub api_key: Option<ApiKey>,
    pub connect_timeout: Duration,
    /// For the whole request, answer included.
    pub request_timeout: Duration,
    /// Retries after the first attempt (a plain 500 gets at most one).
    pub retries: u32,
    pub backoff_base: Duration,
    pub backoff_max: Duration,
    /// `max_tokens` of each request: room for ~40 points and the sentence.
    pub max_tokens: u32,
    /// For the whole perception step (model discovery, every class's
    /// request, retries and backoff together): past it, perception fails.
    pub deadline: Duration,
}

impl VlmConfig {
    /// Defaults: connect 5 s, request 120 s, 3 retries from 0.5 s up to 8 s,
    /// the whole step 180 s.
    pub fn new(url: impl Into<String>) -> VlmConfig {
        VlmConfig {
            url: url.into(),
            model: None,
            api_key: None,
            connect_timeout: Duration::from_secs(5),
            request_timeout: Duration::from_secs(120),
            retries: 3,
            backoff_base: Duration::from_millis(500),
            backoff_max: Duration::from_secs(8),
            max_tokens: 600,
            deadline: DEFAULT_DEADLINE,
        }
    }

    /// URL from `url`, else `IMPEDANCEGPT_VLM_URL`, else [`DEFAULT_URL`]; key from the environment.
    pub fn from_env(url: Option<String>) -> VlmConfig {
        let url = url
            .or_else(|| std::env::var(URL_ENV).ok().filter(|u| !u.trim().is_empty()))
            .unwrap_or_else(|| DEFAULT_URL.to_string());
        VlmConfig {
            api_key: ApiKey::from_env(),
            ..VlmConfig::new(url)
        }
    }
}

/// What the model said to one prompt.
#[derive(Debug, Clone, PartialEq)]
pub struct VlmAnswer {
    pub text: String,
    /// `stop`, `length`, … as the server reported it.
    pub finish_reason: Option<String>,
}

impl VlmAnswer {
    /// The answer was cut off at `max_tokens`.
    pub fn truncated(&self) -> bool {
        self.finish_reason.as_deref() == Some("length")
    }
}

/// A failed exchange with the server. Each variant prints as one line that
/// names the URL and what to check.
#[derive(Debug, thiserror::Error)]
pub enum VlmError {
    #[error("--vlm-url {url:?} is not a usable http(s) URL: {message}")]
    BadUrl { url: String, message: String },
    #[error("VLM server {url} unreachable after {attempts} attempt(s): {message}; check the server is running and --vlm-url / {URL_ENV}")]
    Unreachable {
        url: String,
        attempts: u32,
        message: String,
    },
    #[error("VLM server {url} did not answer within {timeout_s} s ({attempts} attempt(s)); check the model is loaded, or raise --vlm-timeout-s")]
    Timeout {
        url: String,
        attempts: u32,
        timeout_s: f64,
    },
    #[error("VLM server {url} answered HTTP {status}{}: {message}; {hint}", attempts_note(*attempts))]
    Status {
        url: String,
        status: u16,
        attempts: u32,
        message: String,
        hint: &'static str,
    },
    #[error("VLM server {url} sent a reply that is not a chat completion: {message}; check --vlm-url points at an OpenAI-compatible /v1 endpoint")]
    BadReply { url: String, message: String },
    #[error("VLM server {url}: perception gave up after {spent_s:.1} s (the deadline, --vlm-deadline-s); check the server is answering")]
    Deadline { url: String, spent_s: f64 },
    #[error("the VLM's answer for {class} holds {points} points (more than {limit}): a model gone wrong, not a scene; check the prompt and --vlm-model")]
    TooManyPoints {
        class: String,
        points: usize,
        limit: usize,
    },
    #[error("VLM server {url} sent a reply over {limit_bytes} bytes (a Molmo answer is a few kilobytes); stopped reading; check --vlm-url points at the model server")]
    TooLarge { url: String, limit_bytes: usize },
}

fn attempts_note(attempts: u32) -> String {
    if attempts > 1 {
        format!(" after {attempts} attempts")
    } else {
        String::new()
    }
}

fn hint(status: u16) -> &'static str {
    match status {
        401 | 403 => "check IMPEDANCEGPT_VLM_API_KEY matches the server's --api-key",
        404 => "check --vlm-url ends in /v1 and --vlm-model names a served model (GET <url>/models lists them)",
        413 => "the request is too large for the server; try --crop",
        400 | 422 => "check the server serves a vision model with --limit-mm-per-prompt and a long enough --max-model-len",
        408 | 429 => "the server is overloaded; try again later",
        _ => "see the server's log",
    }
}

/// The OpenAI-compatible client.
#[derive(Debug, Clone)]
pub struct MolmoClient {
    http: reqwest::Client,
    cfg: VlmConfig,
    base: String,
}

#[derive(Deserialize)]
struct Completion {
    choices: Vec<Choice>,
}

#[derive(Deserialize)]
struct Choice {
    message: Message,
    #[serde(default)]
    finish_reason: Option<String>,
}

#[derive(Deserialize)]
struct Message {
    #[serde(default)]
    content: Option<String>,
}

#[derive(Deserialize)]
struct Models {
    data: Vec<ModelEntry>,
}

#[derive(Deserialize)]
struct ModelEntry {
    id: String,
}

impl MolmoClient {
    pub fn new(cfg: VlmConfig) -> Result<MolmoClient, VlmError> {
        let base = cfg.url.trim().trim_end_matches('/').to_string();
        let bad = |message: String| VlmError::BadUrl {
            url: cfg.url.clone(),
            message,
        };
        let parsed = reqwest::Url::parse(&base).map_err(|e| bad(e.to_string()))?;
        if !matches!(parsed.scheme(), "http" | "https") {
            return Err(bad(format!(
                "scheme {:?} is not http or https",
                parsed.scheme()
            )));
        }
        let http = reqwest::Client::builder()
            .connect_timeout(cfg.connect_timeout)
            .timeout(cfg.request_timeout)
            .build()
            .map_err(|e| bad(e.to_string()))?;
        Ok(MolmoClient { http, cfg, base })
    }

    pub fn config(&self) -> &VlmConfig {
        &self.cfg
    }

    /// The model to ask: `--vlm-model`, else the served one (a name holding
    /// "molmo" first).
    pub async fn model(&self) -> Result<String, VlmError> {
        if let Some(m) = &self.cfg.model {
            return Ok(m.clone());
        }
        let url = format!("{}/models", self.base);
        let body = self.send(&url, || self.http.get(&url)).await?;
        let models: Models = serde_json::from_str(&body).map_err(|e| VlmError::BadReply {
            url: url.clone(),
            message: format!("the model list does not parse: {e}"),
        })?;
        let ids: Vec<String> = models.data.into_iter().map(|m| m.id).collect();
        ids.iter()
            .find(|id| id.to_ascii_lowercase().contains("molmo"))
            .or(ids.first())
            .cloned()
            .ok_or(VlmError::BadReply {
                url,
                message: "it serves no model; pass --vlm-model".into(),
            })
    }

    /// Ask one prompt about one image (a `data:` URL).
    pub async fn ask(
        &self,
        model: &str,
        prompt: &str,
        image_data_url: &str,
    ) -> Result<VlmAnswer, VlmError> {
        let url = format!("{}/chat/completions", self.base);
        let body = json!({
            "model": model,
            "messages": [{
                "role": "user",
                "content": [
                    { "type": "text", "text": prompt },
                    { "type": "image_url", "image_url": { "url": image_data_url } }
                ]
            }],
            "temperature": 0,
            "max_tokens": self.cfg.max_tokens,
        });
        let text = self.send(&url, || self.http.post(&url).json(&body)).await?;
        let bad = |message: String| VlmError::BadReply {
            url: url.clone(),
            message,
        };
        let c: Completion =
            serde_json::from_str(&text).map_err(|e| match error_message(&text) {
                Some(m) => bad(format!("an error object: {m}")),
                None => bad(format!("{e}")),
            })?;
        let choice = c
            .choices
            .into_iter()
            .next()
            .ok_or_else(|| bad("no choices in the reply".into()))?;
        Ok(VlmAnswer {
            text: choice.message.content.unwrap_or_default(),
            finish_reason: choice.finish_reason,
        })
    }

    /// Send with retries; the body of the first 2xx reply.
    async fn send(
        &self,
        url: &str,
        build: impl Fn() -> reqwest::RequestBuilder,
    ) -> Result<String, VlmError> {
        let mut attempt: u32 = 0;
        let mut retried_500 = false;
        loop {
            attempt += 1;
            let mut req = build();
            if let Some(key) = &self.cfg.api_key {
                req = req.bearer_auth(&key.0);
            }
            let (error, retry_after) = match req.send().await {
                Ok(resp) => {
                    let status = resp.status().as_u16();
                    let retry_after = retry_after(&resp);
                    match read_bounded(resp, MAX_REPLY_BYTES).await {
                        Err(Bounded::TooLarge) => {
                            return Err(VlmError::TooLarge {
                                url: url.to_string(),
                                limit_bytes: MAX_REPLY_BYTES,
                            })
                        }
                        Err(Bounded::Http(e)) => (self.transport(url, attempt, e), None),
                        Ok(body) if (200..300).contains(&status) => return Ok(body),
                        Ok(body) => {
                            let err = VlmError::Status {
                                url: url.to_string(),
                                status,
                                attempts: attempt,
                                message: error_message(&body).unwrap_or_else(|| snippet(&body)),
                                hint: hint(status),
                            };
                            let retryable = match status {
                                408 | 429 | 502..=504 => true,
                                // A plain 500 is often a bug, not a blip: once.
                                500 => !std::mem::replace(&mut retried_500, true),
                                // 501, 505…, and every other 4xx: retrying cannot help.
                                _ => false,
                            };
                            if !retryable {
                                return Err(err);
                            }
                            (err, retry_after)
                        }
                    }
                }
                Err(e) => (self.transport(url, attempt, e), None),
            };
            if attempt > self.cfg.retries {
                return Err(error);
            }
            let delay = retry_after
                .map(|d| d.min(MAX_RETRY_AFTER))
                .unwrap_or_else(|| self.backoff(attempt));
            tokio::time::sleep(delay).await;
        }
    }

    fn transport(&self, url: &str, attempts: u32, e: reqwest::Error) -> VlmError {
        if e.is_timeout() {
            VlmError::Timeout {
                url: url.to_string(),
                attempts,
                timeout_s: self.cfg.request_timeout.as_secs_f64(),
            }
        } else {
            VlmError::Unreachable {
                url: url.to_string(),
                attempts,
                message: error_chain(&e),
            }
        }
    }

    /// base · 2^(attempt−1), capped, times a jitter factor in [0.5, 1).
    fn backoff(&self, attempt: u32) -> Duration {
        let exp = self
            .cfg
            .backoff_base
            .saturating_mul(1u32 << attempt.saturating_sub(1).min(16));
        let capped = exp.min(self.cfg.backoff_max);
        capped.mul_f64(rand::rng().random_range(0.5..1.0))
    }
}

/// The `Retry-After` header in seconds (HTTP dates fall back to backoff).
/// Why a bounded read stopped.
enum Bounded {
    TooLarge,
    Http(reqwest::Error),
}

/// The body as text, read chunk by chunk and given up on past `limit`
/// bytes (a declared Content-Length over it is refused before reading).
async fn read_bounded(mut resp: reqwest::Response, limit: usize) -> Result<String, Bounded> {
    if resp.content_length().is_some_and(|n| n > limit as u64) {
        return Err(Bounded::TooLarge);
    }
    let mut body: Vec<u8> = Vec::new();
    while let Some(chunk) = resp.chunk().await.map_err(Bounded::Http)? {
        if body.len() + chunk.len() > limit {
            return Err(Bounded::TooLarge);
        }
        body.extend_from_slice(&chunk);
    }
    Ok(String::from_utf8_lossy(&body).into_owned())
}

fn retry_after(resp: &reqwest::Response) -> Option<Duration> {
    let v = resp
        .headers()
        .get(reqwest::header::RETRY_AFTER)?
        .to_str()
        .ok()?;
    let s: f64 = v.trim().parse().ok()?;
    (s.is_finite() && s >= 0.0)
        .then(|| Duration::from_secs_f64(s.min(MAX_RETRY_AFTER.as_secs_f64())))
}

/// The message of either vLLM error shape (`{"object":"error","message":…}`
/// or `{"error":{"message":…}}`), or FastAPI's `{"detail":…}`.
pub fn error_message(body: &str) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(body).ok()?;
    let pick = |v: &serde_json::Value| -> Option<String> {
        match v {
            serde_json::Value::String(s) => Some(s.clone()),
            serde_json::Value::Null => None,
            other => Some(other.to_string()),
        }
    };
    if v.get("object").and_then(|o| o.as_str()) == Some("error") {
        return v.get("message").and_then(pick).map(|m| snippet(&m));
    }
    if let Some(e) = v.get("error") {
        return e
            .get("message")
            .and_then(pick)
            .or_else(|| pick(e))
            .map(|m| snippet(&m));
    }
    v.get("detail").and_then(pick).map(|m| snippet(&m))
}

/// At most 200 characters of a body, on one line.
fn snippet(s: &str) -> String {
    let one: String = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if one.is_empty() {
        return "(empty body)".into();
    }
    match one.char_indices().nth(200) {
        Some((i, _)) => format!("{}…", &one[..i]),
        None => one,
    }
}

/// The causes of a transport error ("tcp connect error: Connection refused"),
/// without reqwest's own top line, which repeats the URL.
fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let Some(first) = e.source() else {
        return e.to_string();
    };
    let mut parts = vec![first.to_string()];
    let mut cur = first.source();
    while let Some(s) = cur {
        let t = s.to_string();
        if !parts.iter().any(|p| p.contains(&t)) {
            parts.push(t);
        }
        cur = s.source();
    }
    parts.join(": ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_vllm_error_shapes() {
        let a = r#"{"object":"error","message":"The model `x` does not exist.","type":"NotFoundError","param":null,"code":404}"#;
        assert_eq!(
            error_message(a).as_deref(),
            Some("The model `x` does not exist.")
        );
        let b = r#"{"error":{"message":"Unauthorized","type":"invalid_request_error","code":401}}"#;
        assert_eq!(error_message(b).as_deref(), Some("Unauthorized"));
        assert_eq!(
            error_message(r#"{"detail":"Not Found"}"#).as_deref(),
            Some("Not Found")
        );
        assert_eq!(error_message("<html>"), None);
        assert_eq!(snippet(&"é".repeat(300)).chars().count(), 201);
    }

    #[test]
    fn key_is_redacted_and_urls_checked() {
        let mut cfg = VlmConfig::new("http://127.0.0.1:1/v1/");
        cfg.api_key = Some(ApiKey::new("sk-secret-123"));
        let client = MolmoClient::new(cfg).unwrap();
        let shown = format!("{client:?}");
        assert!(
            !shown.contains("sk-secret-123") && shown.contains("redacted"),
            "{shown}"
        );
        assert_eq!(client.base, "http://127.0.0.1:1/v1");
        assert!(matches!(
            MolmoClient::new(VlmConfig::new("ftp://x")),
            Err(VlmError::BadUrl { .. })
        ));
        assert!(matches!(
            MolmoClient::new(VlmConfig::new("not a url")),
            Err(VlmError::BadUrl { .. })
        ));
    }

    #[test]
    fn backoff_grows_and_is_capped() {
        let client = MolmoClient::new(VlmConfig::new("http://127.0.0.1:1/v1")).unwrap();
        for attempt in 1..40 {
            let d = client.backoff(attempt);
            let full = (Duration::from_millis(500) * 2u32.pow((attempt - 1).min(16)))
                .min(Duration::from_secs(8));
            assert!(d >= full / 2 && d < full, "attempt {attempt}: {d:?}");
        }
    }
}
