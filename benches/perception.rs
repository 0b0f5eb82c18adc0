//! Perception without the model's own time, for a 1920×1080 JPEG ceiling
//! frame: decode + downscale to 1008 px + JPEG encode + base64 (`prepare`),
//! then parse three Molmo answers + map to metres + build the scene +
//! features + description (`interpret`), and both together (`total`, the
//! figure held to < 30 ms). Run: `cargo bench --bench perception`.

use criterion::{criterion_group, criterion_main, Criterion};
use image::{ImageFormat, Rgb, RgbImage};
use impedancegpt::perception::{
    assemble, image::prepare_image, CameraMap, ClassAnswer, ObjectClass, SceneSetup,
};
use std::hint::black_box;
use std::io::Cursor;

/// A camera-like frame: smooth shading, texture and a few blobs, so the JPEG
/// has realistic entropy (about 0.3–0.5 MB).
fn frame_jpeg() -> Vec<u8> {
    let img = RgbImage::from_fn(1920, 1080, |x, y| {
        let h = (x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)) % 23;
        let blob = ((x as i32 - 600).pow(2) + (y as i32 - 500).pow(2) < 90 * 90) as u32 * 80;
        Rgb([
            (60 + x / 16 + h + blob) as u8,
            (70 + y / 10 + h) as u8,
            (90 + (x + y) / 30 + h) as u8,
        ])
    });
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), ImageFormat::Jpeg)
        .unwrap();
    out
}

fn answers() -> Vec<ClassAnswer> {
    let text = [
        (
            ObjectClass::Human,
            r#" <points x1="25.0" y1="50.0" x2="40.0" y2="52.0" x3="31.5" y3="70.2" alt="human">human</points>"#,
        ),
        (
            ObjectClass::Stand,
            r#"Counting the <points x1="75.0" y1="30.0" x2="80.1" y2="62.4" alt="cylindrical stand">cylindrical stand</points> shows a total of 2."#,
        ),
        (
            ObjectClass::Gate,
            r#"<points coords="1 1 500 200 2 500 800" alt="gate post">gate post</points>"#,
        ),
    ];
    text.iter()
        .map(|(class, answer)| ClassAnswer {
            class: *class,
            prompt: class.default_prompt().into(),
            answer: answer.to_string(),
            finish_reason: Some("stop".into()),
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let jpeg = frame_jpeg();
    let setup = SceneSetup::new([-0.9, 0.0], [0.9, 0.0]);
    let camera = CameraMap::spanning(setup.arena.min, setup.arena.max);
    let geometry = prepare_image(&jpeg, None).unwrap().geometry;
    assert_eq!(geometry.sent_px, [1008, 567]);
    let mut g = c.benchmark_group("perception");
    g.sample_size(30);
    g.bench_function("prepare_1920x1080_jpeg", |b| {
        b.iter(|| prepare_image(black_box(&jpeg), None).unwrap())
    });
    g.bench_function("interpret_3_answers", |b| {
        b.iter(|| assemble("m", geometry, &camera, &setup, black_box(answers())).unwrap())
    });
    g.bench_function("total_1920x1080_jpeg", |b| {
        b.iter(|| {
            let img = prepare_image(black_box(&jpeg), None).unwrap();
            black_box(&img.data_url);
            assemble("m", img.geometry, &camera, &setup, answers()).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
