//! Properties of generated images: determinism, points inside and on visible structure, per-type
//! known cases.

use synthetic_shapes::canvas::Canvas;
use synthetic_shapes::shapes::{sample_polygon_vertices, Checkerboard, Polygon};
use synthetic_shapes::{generate, generate_range, GeneratorConfig, Sample, ShapeKind};

fn config_for(kind: ShapeKind) -> GeneratorConfig {
    GeneratorConfig { types: vec![kind], ..GeneratorConfig::default() }
}

/// Standard deviation of the grey levels in the 5×5 window around the pixel nearest to `p`.
fn local_std(s: &Sample, p: [f32; 2]) -> f32 {
    let (w, h) = s.image.dimensions();
    let (cx, cy) = ((p[0] + 0.5).floor() as i64, (p[1] + 0.5).floor() as i64);
    let mut v = Vec::new();
    for dy in -2..=2i64 {
        for dx in -2..=2i64 {
            let (x, y) = (cx + dx, cy + dy);
            if x >= 0 && y >= 0 && x < w as i64 && y < h as i64 {
                v.push(s.image.get_pixel(x as u32, y as u32)[0]);
            }
        }
    }
    let m = v.iter().sum::<f32>() / v.len() as f32;
    (v.iter().map(|a| (a - m) * (a - m)).sum::<f32>() / v.len() as f32).sqrt()
}

#[test]
fn same_seed_same_dataset_and_parallel_equals_sequential() {
    let cfg = GeneratorConfig::default();
    let par = generate_range(&cfg, 11, 0..24).unwrap();
    let seq: Vec<Sample> = (0..24).map(|i| generate(&cfg, 11, i).unwrap()).collect();
    assert_eq!(par, seq);
    // An image does not depend on which others were generated before it.
    assert_eq!(generate(&cfg, 11, 17).unwrap(), par[17]);
    let other = generate_range(&cfg, 12, 0..24).unwrap();
    assert!(other.iter().zip(&par).all(|(a, b)| a.image != b.image), "another seed gives other images");
}

#[test]
fn every_point_is_inside_and_on_visible_structure() {
    for kind in ShapeKind::ALL {
        let samples = generate_range(&config_for(kind), 5, 0..40).unwrap();
        let mut total = 0;
        for (i, s) in samples.iter().enumerate() {
            assert_eq!(s.kind, kind);
            assert!(
                s.image.as_raw().iter().all(|v| (0.0..=1.0).contains(v)),
                "{kind} #{i}: value outside [0, 1]"
            );
            for &p in &s.keypoints {
                assert!(
                    p[0] >= -0.5 && p[1] >= -0.5 && p[0] < 159.5 && p[1] < 119.5,
                    "{kind} #{i}: {p:?} outside"
                );
                // A flat 5×5 neighbourhood (std < 0.02 grey levels, about 5/255) would be an invisible corner.
                let sd = local_std(s, p);
                assert!(sd > 0.02, "{kind} #{i}: point {p:?} on a flat area (std {sd})");
            }
            total += s.keypoints.len();
        }
        assert_eq!(total > 0, kind.has_points(), "{kind}: {total} points in 40 images");
    }
}

#[test]
fn per_type_point_counts() {
    let count = |kind, check: &dyn Fn(usize) -> bool| {
        for (i, s) in generate_range(&config_for(kind), 8, 0..40).unwrap().iter().enumerate() {
            assert!(check(s.keypoints.len()), "{kind} #{i}: {} points", s.keypoints.len());
        }
    };
    // Stars: the centre and 3–5 tips, all inside by construction.
    count(ShapeKind::Star, &|n| (4..=6).contains(&n));
    // Polygon: at least a triangle, at most 7 corners (the polygon lies inside the image).
    count(ShapeKind::Polygon, &|n| (3..=7).contains(&n));
    // Lines: two ends each (ends are sampled inside the image), 1–9 lines.
    count(ShapeKind::Lines, &|n| n % 2 == 0 && (2..=18).contains(&n));
    // Cube: at most the 7 visible corners.
    count(ShapeKind::Cube, &|n| n <= 7);
    count(ShapeKind::Ellipses, &|n| n == 0);
    count(ShapeKind::GaussianNoise, &|n| n == 0);
}

#[test]
fn checkerboard_of_r_by_c_cells_has_all_vertices_as_points() {
    let (rows, cols) = (3usize, 4usize);
    // A sheared board well inside a 160×120 canvas: vertex (i, j) at (20 + 25j + 4i, 15 + 22i + 2j).
    let vertices: Vec<[f64; 2]> = (0..=rows)
        .flat_map(|i| {
            (0..=cols).map(move |j| {
                [20.0 + 25.0 * j as f64 + 4.0 * i as f64, 15.0 + 22.0 * i as f64 + 2.0 * j as f64]
            })
        })
        .collect();
    let colors = (0..rows * cols).map(|k| if (k / cols + k % cols) % 2 == 0 { 0.1 } else { 0.9 }).collect();
    let board = Checkerboard { rows, cols, vertices: vertices.clone(), colors };
    let mut c = Canvas::filled(160, 120, 0.5);
    let pts = board.draw(&mut c);
    assert_eq!(pts.len(), (rows + 1) * (cols + 1));
    assert_eq!(pts, vertices, "every vertex, border ones included, in row-major order");
    // Hand check: the centre of cell (1, 2) has that cell's colour (1 + 2 is odd: 0.9).
    let centre = [20.0 + 25.0 * 2.5 + 4.0 * 1.5, 15.0 + 22.0 * 1.5 + 2.0 * 2.5];
    assert!((c.sample_nearest(centre) - 0.9).abs() < 1e-6);
    // A board partly outside keeps only the inside vertices.
    let shifted = Checkerboard { vertices: vertices.iter().map(|p| [p[0] + 60.0, p[1]]).collect(), ..board };
    let inside = shifted.vertices.iter().filter(|p| p[0] < 159.5).count();
    assert!(inside < 20);
    assert_eq!(shifted.draw(&mut Canvas::filled(160, 120, 0.5)).len(), inside);
}

#[test]
fn triangle_has_three_points_at_its_corners() {
    let tri = Polygon { vertices: vec![[30.0, 20.0], [120.0, 35.0], [60.0, 100.0]] };
    let mut c = Canvas::filled(160, 120, 0.2);
    let pts = tri.draw(&mut c, 0.8);
    assert_eq!(pts.len(), 3);
    assert_eq!(pts, tri.vertices);
    // Inside is the shape's colour, outside the background; the corner pixel is a mix.
    assert!((c.get(70, 50) - 0.8).abs() < 1e-6);
    assert!((c.get(5, 5) - 0.2).abs() < 1e-6);
    let corner = c.get(30, 20);
    assert!(corner > 0.2 + 1e-3 && corner < 0.8 - 1e-3, "the corner pixel is anti-aliased: {corner}");
}

#[test]
fn sampled_polygons_have_only_sharp_enough_corners() {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let c = Canvas::filled(160, 120, 0.5);
    for _ in 0..200 {
        let (v, _, _) = sample_polygon_vertices(&mut rng, &c);
        let n = v.len();
        assert!((3..=7).contains(&n));
        for i in 0..n {
            let (a, p, b) = (v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
            let ang = synthetic_shapes::geometry::angle_between(
                [a[0] - p[0], a[1] - p[1]],
                [b[0] - p[0], b[1] - p[1]],
            );
            assert!(ang < 2.0 * std::f64::consts::PI / 3.0, "corner of {} degrees", ang.to_degrees());
        }
    }
}

#[test]
fn config_round_trips_through_json_and_rejects_unknown_fields() {
    let cfg = GeneratorConfig { types: vec![ShapeKind::Cube, ShapeKind::Star], ..GeneratorConfig::default() };
    let json = serde_json::to_string(&cfg).unwrap();
    assert!(json.contains("\"cube\""));
    let back: GeneratorConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, cfg);
    let partial: GeneratorConfig = serde_json::from_str(r#"{"height": 64, "width": 96}"#).unwrap();
    assert_eq!((partial.height, partial.width, partial.types.len()), (64, 96, 9));
    assert!(serde_json::from_str::<GeneratorConfig>(r#"{"hieght": 64}"#).is_err());
    let bad = GeneratorConfig { types: vec![], ..GeneratorConfig::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("types"));
    let tiny = GeneratorConfig { height: 8, ..GeneratorConfig::default() };
    assert!(tiny.validate().is_err());
}

#[test]
fn other_sizes_work() {
    let cfg = GeneratorConfig { height: 64, width: 48, ..GeneratorConfig::default() };
    for s in generate_range(&cfg, 2, 0..60).unwrap() {
        assert_eq!(s.image.dimensions(), (48, 64));
        assert!(s.keypoints.iter().all(|p| p[0] < 47.5 && p[1] < 63.5));
    }
}
