//! Two bricks' images made one (sort-last compositing, issue 33), pixel by
//! pixel in GUIDE.md §4 values, by the model's own [`Composite`] rule: sums,
//! products of transmittances and maxima in any order; `over` and the nearest
//! hit front to back, the front brick's pixel first. Each rule is associative
//! with the empty brick's image as its identity, so MPI may reduce the ranks'
//! images in any grouping it likes (and in any order for the rules that
//! commute).

use crate::optics::{Composite, Model};

/// A pixel's four §4 values.
pub type Pixel = [f32; 4];

/// The image of a brick with no cells: what every rule leaves unchanged.
pub fn empty(rule: Composite) -> Pixel {
    match rule {
        // Transmittance 1 in colour, 1 − transmittance = 0 in alpha.
        Composite::Product => [1.0, 1.0, 1.0, 0.0],
        _ => [0.0; 4],
    }
}

/// `front` and `back` (the brick behind it, where order matters) as one pixel.
pub fn combine(rule: Composite, front: Pixel, back: Pixel) -> Pixel {
    let [f, b] = [front, back];
    match rule {
        Composite::Sum => std::array::from_fn(|i| f[i] + b[i]),
        Composite::SumColorMaxAlpha => [f[0] + b[0], f[1] + b[1], f[2] + b[2], f[3].max(b[3])],
        Composite::Max => std::array::from_fn(|i| f[i].max(b[i])),
        // Colour: transmittances multiply; alpha is 1 − transmittance.
        Composite::Product => [
            f[0] * b[0],
            f[1] * b[1],
            f[2] * b[2],
            1.0 - (1.0 - f[3]) * (1.0 - b[3]),
        ],
        // C = C_f + T_f · C_b with T = 1 − A (colour premultiplied).
        Composite::Over => {
            let t = 1.0 - f[3];
            [
                f[0] + t * b[0],
                f[1] + t * b[1],
                f[2] + t * b[2],
                f[3] + t * b[3],
            ]
        }
        // The front brick's hit hides the back's.
        Composite::Nearest => {
            if f[3] > 0.0 {
                f
            } else {
                b
            }
        }
    }
}

/// `back` becomes `front` composited over it, pixel by pixel (the layout of
/// MPI's user function: `inoutvec = invec ∘ inoutvec`).
pub fn combine_into(rule: Composite, front: &[f32], back: &mut [f32]) {
    for (f, b) in front.chunks_exact(4).zip(back.chunks_exact_mut(4)) {
        let out = combine(rule, [f[0], f[1], f[2], f[3]], [b[0], b[1], b[2], b[3]]);
        b.copy_from_slice(&out);
    }
}

/// Whether the bricks must come front to back: `over`, and the nearest hit,
/// which §4 values carry no depth for (the front brick's hit is the nearer:
/// the bricks are disjoint boxes).
pub fn ordered(rule: Composite) -> bool {
    matches!(rule, Composite::Over | Composite::Nearest)
}

/// The rule for a model.
pub fn rule(model: Model) -> Composite {
    model.spec().composite
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULES: [Composite; 6] = [
        Composite::Sum,
        Composite::SumColorMaxAlpha,
        Composite::Max,
        Composite::Product,
        Composite::Over,
        Composite::Nearest,
    ];

    fn close(a: Pixel, b: Pixel) -> bool {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-6 * (1.0 + x.abs()))
    }

    /// Associative with the empty image as identity on both sides, and
    /// commutative wherever the bricks need no order.
    #[test]
    fn every_rule_is_associative_with_the_empty_brick_as_identity() {
        let px = [
            [0.2, 0.1, 0.05, 0.3],
            [0.0, 0.4, 0.3, 0.6],
            [0.0, 0.0, 0.0, 0.0], // no cell on the ray (§4: black, alpha 0)
            [0.5, 0.2, 0.7, 0.05],
            [0.3, 0.3, 0.1, 0.9],
        ];
        for rule in RULES {
            let e = empty(rule);
            for &a in &px {
                assert!(close(combine(rule, e, a), a), "{rule:?} left identity");
                assert!(close(combine(rule, a, e), a), "{rule:?} right identity");
                for &b in &px {
                    for &c in &px {
                        let l = combine(rule, combine(rule, a, b), c);
                        let r = combine(rule, a, combine(rule, b, c));
                        assert!(close(l, r), "{rule:?}: {l:?} against {r:?}");
                    }
                    if !ordered(rule) {
                        assert!(close(combine(rule, a, b), combine(rule, b, a)), "{rule:?}");
                    }
                }
            }
        }
        // The ordered ones do not commute: a red half-opaque layer (or hit)
        // before a blue one.
        let (red, blue) = ([0.5, 0.0, 0.0, 0.5], [0.0, 0.0, 0.5, 0.5]);
        for rule in [Composite::Over, Composite::Nearest] {
            assert!(ordered(rule));
            assert_ne!(combine(rule, red, blue), combine(rule, blue, red));
        }
    }

    /// Two absorbing layers: transmittances multiply (exp(−τ₁)·exp(−τ₂)), and
    /// two emission–absorption layers give the front-to-back integral.
    #[test]
    fn layers_compose_as_their_integrals() {
        let (t1, t2) = ((-0.3f32).exp(), (-0.5f32).exp());
        let a = combine(
            Composite::Product,
            [t1, t1, t1, 1.0 - t1],
            [t2, t2, t2, 1.0 - t2],
        );
        assert!(close(a, [t1 * t2, t1 * t2, t1 * t2, 1.0 - t1 * t2]));
        // Constant colour c and extinction over lengths l1 then l2: C = c(1 − T).
        let (c, k, l1, l2) = (0.8f32, 1.5f32, 0.4f32, 0.7f32);
        let layer = |l: f32| {
            let t = (-k * l).exp();
            [c * (1.0 - t), 0.0, 0.0, 1.0 - t]
        };
        let both = combine(Composite::Over, layer(l1), layer(l2));
        assert!(
            close(both, layer(l1 + l2)),
            "{both:?} against {:?}",
            layer(l1 + l2)
        );
    }
}
