//! The one abstraction for "a known mapping between two images", the trivial mapping, and the
//! composition of two mappings.

/// A known mapping between image A (original) and image B (warped), both in pixels (`docs/conventions.md` §1).
///
/// Adaptation, losses and metrics use only this trait, so they never branch on the kind of mapping.
pub trait ImageMapping: Send + Sync {
    /// Map a pixel of A to B; `None` where the mapping is undefined (e.g. beyond the fisheye model's
    /// invertible range, or behind the camera).
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]>;
    /// Map a pixel of B back to A; `None` where undefined.
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]>;
    /// `[width, height]` of image A.
    fn size_a(&self) -> [u32; 2];
    /// `[width, height]` of image B.
    fn size_b(&self) -> [u32; 2];
}

/// The identity mapping between two images of the same size (e.g. illumination pairs, or the
/// identity member of an adaptation set).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Identity {
    /// `[width, height]` of both images, pixels.
    pub size: [u32; 2],
}

impl ImageMapping for Identity {
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
        Some(a)
    }
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        Some(b)
    }
    fn size_a(&self) -> [u32; 2] {
        self.size
    }
    fn size_b(&self) -> [u32; 2] {
        self.size
    }
}

/// A reference to a mapping, or a box holding one, is that mapping.
macro_rules! delegate_mapping {
    ($($pointer:ty),*) => {$(
        impl<T: ImageMapping + ?Sized> ImageMapping for $pointer {
            fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
                (**self).forward(a)
            }
            fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
                (**self).inverse(b)
            }
            fn size_a(&self) -> [u32; 2] {
                (**self).size_a()
            }
            fn size_b(&self) -> [u32; 2] {
                (**self).size_b()
            }
        }
    )*};
}

delegate_mapping!(&T, Box<T>);

/// `second ∘ first`: A → B through `first`, then B → C through `second` (C is this mapping's image
/// B). Undefined wherever either step is.
#[derive(Clone, Debug)]
pub struct Composed<F, S> {
    first: F,
    second: S,
}

impl<F: ImageMapping, S: ImageMapping> Composed<F, S> {
    /// Errors when `first`'s image B is not the size of `second`'s image A.
    pub fn new(first: F, second: S) -> anyhow::Result<Composed<F, S>> {
        anyhow::ensure!(
            first.size_b() == second.size_a(),
            "cannot compose a mapping onto {:?} pixels with one from {:?} pixels",
            first.size_b(),
            second.size_a()
        );
        Ok(Composed { first, second })
    }
}

impl<F: ImageMapping, S: ImageMapping> ImageMapping for Composed<F, S> {
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
        self.second.forward(self.first.forward(a)?)
    }
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        self.first.inverse(self.second.inverse(b)?)
    }
    fn size_a(&self) -> [u32; 2] {
        self.first.size_a()
    }
    fn size_b(&self) -> [u32; 2] {
        self.second.size_b()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Homography;

    fn affine(s: f64, tx: f64, ty: f64, a: [u32; 2], b: [u32; 2]) -> Homography {
        Homography::new([[s, 0.0, tx], [0.0, s, ty], [0.0, 0.0, 1.0]], a, b).unwrap()
    }

    #[test]
    fn composition_applies_first_then_second_and_inverts() {
        let c = Composed::new(
            affine(2.0, 1.0, 0.0, [10, 10], [20, 30]),
            affine(1.0, 0.0, -3.0, [20, 30], [20, 30]),
        )
        .unwrap();
        // (x, y) → (2x + 1, 2y) → (2x + 1, 2y − 3), an order-dependent result
        let f = c.forward([1.0, 2.0]).unwrap();
        assert!((f[0] - 3.0).abs() < 1e-12 && (f[1] - 1.0).abs() < 1e-12, "{f:?}");
        let back = c.inverse([3.0, 1.0]).unwrap();
        assert!((back[0] - 1.0).abs() < 1e-12 && (back[1] - 2.0).abs() < 1e-12);
        assert_eq!((c.size_a(), c.size_b()), ([10, 10], [20, 30]));
        assert!(Composed::new(
            affine(1.0, 0.0, 0.0, [10, 10], [10, 10]),
            affine(1.0, 0.0, 0.0, [11, 10], [11, 10])
        )
        .is_err());
    }

    #[test]
    fn composition_is_undefined_where_a_step_is() {
        struct Half;
        impl ImageMapping for Half {
            fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
                (a[0] < 5.0).then_some(a)
            }
            fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
                (b[0] < 5.0).then_some(b)
            }
            fn size_a(&self) -> [u32; 2] {
                [10, 10]
            }
            fn size_b(&self) -> [u32; 2] {
                [10, 10]
            }
        }
        let c = Composed::new(&Half, affine(1.0, 2.0, 0.0, [10, 10], [10, 10])).unwrap();
        assert_eq!(c.forward([6.0, 0.0]), None);
        assert_eq!(c.forward([1.0, 0.0]), Some([3.0, 0.0]));
        assert_eq!(c.inverse([6.0, 0.0]), Some([4.0, 0.0]));
        assert_eq!(c.inverse([8.0, 0.0]), None);
    }
}
