//! The held-out evaluation end to end: an oracle that returns the ground truth scores AP 1, a
//! detector that finds nothing scores 0, and a real baseline lands in between.

use anyhow::Result;
use image::GrayImage;
use keypoints::{Detections, Detector};
use std::collections::HashMap;
use synthetic_shapes::{generate_range, GeneratorConfig};
use training::eval::{evaluate, markdown_table};

struct Oracle(HashMap<Vec<u8>, Vec<[f32; 2]>>, f32);

impl Detector for Oracle {
    fn name(&self) -> &str {
        "oracle"
    }
    fn has_descriptors(&self) -> bool {
        false
    }
    fn detect(&self, image: &GrayImage, _nms: u32, _k: usize) -> Result<Detections> {
        let pts: Vec<[f32; 2]> = self.0[image.as_raw()].iter().map(|p| [p[0] + self.1, p[1]]).collect();
        Ok(Detections { scores: vec![1.0; pts.len()], points: pts, descriptors: None })
    }
}

#[test]
fn oracle_scores_one_shifted_oracle_zero_and_harris_in_between() {
    let samples = generate_range(&GeneratorConfig::default(), 77, 0..30).unwrap();
    let table: HashMap<Vec<u8>, Vec<[f32; 2]>> =
        samples.iter().map(|s| (s.to_gray8().into_raw(), s.keypoints.clone())).collect();
    let exact = evaluate(&Oracle(table.clone(), 0.0), &samples, 4, 1000, 2.0).unwrap();
    assert_eq!(exact.all.ap, Some(1.0));
    assert!(exact.per_type.values().all(|s| s.ap.is_none_or(|ap| ap == 1.0)));
    // 1.5 px off is still within the 2 px correct distance; 2.5 px is not (but may land near
    // another ground-truth point by chance).
    let near = evaluate(&Oracle(table.clone(), 1.5), &samples, 4, 1000, 2.0).unwrap();
    assert_eq!(near.all.ap, Some(1.0));
    let off = evaluate(&Oracle(table, 2.5), &samples, 4, 1000, 2.0).unwrap();
    assert!(off.all.ap.unwrap() < 0.01, "{:?}", off.all.ap);
    let harris = cv_baselines::baseline("harris").unwrap();
    let h = evaluate(harris.as_ref(), &samples, 4, 1000, 2.0).unwrap();
    let ap = h.all.ap.unwrap();
    assert!(ap > 0.0 && ap < 1.0, "harris AP {ap}");
    let md = markdown_table(&[exact, h]);
    assert!(md.starts_with("| method | mAP (all) |"));
    assert_eq!(md.lines().count(), 4);
    assert!(md.contains("| oracle | 1.000 |"));
}
