//! Rings of field angle in which repeatability is also reported: where in a fisheye image a
//! detector loses its points (`docs/conventions.md` §6).

use fisheye_camera::{Camera, FisheyeCamera};

/// Edges (degrees from the optical axis) of the field-angle rings of `eval-robotcar`: θ < 30°,
/// 30° ≤ θ < 60°, θ ≥ 60°.
pub const FIELD_ANGLE_EDGES_DEG: [f64; 2] = [30.0, 60.0];

/// The rings of field angle θ of one camera, `edges_deg` apart (ascending).
#[derive(Clone, Debug)]
pub struct FieldAngleZones {
    camera: FisheyeCamera,
    edges_deg: Vec<f64>,
}

impl FieldAngleZones {
    pub fn new(camera: FisheyeCamera, edges_deg: &[f64]) -> Self {
        FieldAngleZones { camera, edges_deg: edges_deg.to_vec() }
    }

    /// Number of rings (one more than the edges).
    pub fn rings(&self) -> usize {
        self.edges_deg.len() + 1
    }

    /// The edges (degrees) the rings were made with.
    pub fn edges_deg(&self) -> &[f64] {
        &self.edges_deg
    }

    /// The ring of pixel `p` (`[x, y]`, pixel centres at integers), `None` where the camera sees no
    /// ray.
    pub fn zone_of(&self, p: [f64; 2]) -> Option<usize> {
        // a unit ray: its z is cos θ
        let theta_deg = self.camera.unproject(p)?[2].clamp(-1.0, 1.0).acos().to_degrees();
        Some(self.edges_deg.iter().take_while(|&&e| theta_deg >= e).count())
    }

    /// The report's metric name of each ring: `repeatability_theta_0-30`, …, `repeatability_theta_60+`.
    pub fn metric_names(edges_deg: &[f64]) -> Vec<String> {
        let mut lo = 0.0;
        let mut names = Vec::new();
        for &e in edges_deg {
            names.push(format!("repeatability_theta_{lo}-{e}"));
            lo = e;
        }
        names.push(format!("repeatability_theta_{lo}+"));
        names
    }

    /// A table header for each ring: `θ < 30°`, `30–60°`, `θ ≥ 60°`.
    pub fn headers(edges_deg: &[f64]) -> Vec<String> {
        let n = edges_deg.len();
        (0..=n)
            .map(|i| match i {
                0 => format!("θ < {}°", edges_deg.first().copied().unwrap_or(180.0)),
                i if i == n => format!("θ ≥ {}°", edges_deg[n - 1]),
                i => format!("{}–{}°", edges_deg[i - 1], edges_deg[i]),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_follow_the_field_angle_of_the_camera() {
        // equidistant camera ρ = f·θ, f = 100 px per radian, principal point (100, 100)
        let f = 100.0;
        let cam = FisheyeCamera::new(&[f], [100.0, 100.0], 1.0, [201, 201]).unwrap();
        let z = FieldAngleZones::new(cam, &FIELD_ANGLE_EDGES_DEG);
        assert_eq!(z.rings(), 3);
        let at_deg = |deg: f64| [100.0 + f * deg.to_radians(), 100.0];
        assert_eq!(z.zone_of([100.0, 100.0]), Some(0));
        assert_eq!(z.zone_of(at_deg(29.0)), Some(0));
        assert_eq!(z.zone_of(at_deg(31.0)), Some(1));
        assert_eq!(z.zone_of(at_deg(59.0)), Some(1));
        assert_eq!(z.zone_of(at_deg(61.0)), Some(2));
        // the same angle along another direction
        assert_eq!(z.zone_of([100.0, 100.0 - f * 45f64.to_radians()]), Some(1));
    }

    #[test]
    fn names_and_headers_follow_the_edges() {
        assert_eq!(
            FieldAngleZones::metric_names(&FIELD_ANGLE_EDGES_DEG),
            ["repeatability_theta_0-30", "repeatability_theta_30-60", "repeatability_theta_60+"]
        );
        assert_eq!(FieldAngleZones::headers(&FIELD_ANGLE_EDGES_DEG), ["θ < 30°", "30–60°", "θ ≥ 60°"]);
    }
}
