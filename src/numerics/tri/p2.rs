//! The six-node quadratic triangle (P2) in area coordinates, and symmetric
//! quadrature rules on triangles.
//!
//! Node order: corners 0, 1, 2 counter-clockwise, then the mid-edge nodes
//! 3 (edge 0–1), 4 (edge 1–2), 5 (edge 2–0). With area coordinates
//! L = (L₀, L₁, L₂), L₀ + L₁ + L₂ = 1:
//!
//! ```text
//!   N_i = L_i (2 L_i − 1)           (i = 0, 1, 2)
//!   N_3 = 4 L₀ L₁,  N_4 = 4 L₁ L₂,  N_5 = 4 L₂ L₀
//! ```
//!
//! On a straight-sided triangle the ∇L_i are constant, so ∇N follows from
//! ∂N/∂L and [`Triangle::grad_l`].

#![allow(clippy::needless_range_loop)] // index loops mirror the formulas (corners k, k + 1, k + 2)

/// Mid-edge node k + 3 sits between corners `EDGE_CORNERS[k]`.
pub const EDGE_CORNERS: [[usize; 2]; 3] = [[0, 1], [1, 2], [2, 0]];

/// Area coordinates of the six nodes, in node order (corners, then mid-edges).
pub const NODE_AREA_COORDINATES: [[f64; 3]; 6] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.5, 0.5, 0.0],
    [0.0, 0.5, 0.5],
    [0.5, 0.0, 0.5],
];

/// P2 shape functions at area coordinates `l` and their derivatives ∂N_a/∂L_i.
pub fn shape(l: [f64; 3]) -> ([f64; 6], [[f64; 3]; 6]) {
    let [a, b, c] = l;
    let n = [
        a * (2.0 * a - 1.0),
        b * (2.0 * b - 1.0),
        c * (2.0 * c - 1.0),
        4.0 * a * b,
        4.0 * b * c,
        4.0 * c * a,
    ];
    let dn = [
        [4.0 * a - 1.0, 0.0, 0.0],
        [0.0, 4.0 * b - 1.0, 0.0],
        [0.0, 0.0, 4.0 * c - 1.0],
        [4.0 * b, 4.0 * a, 0.0],
        [0.0, 4.0 * c, 4.0 * b],
        [4.0 * c, 0.0, 4.0 * a],
    ];
    (n, dn)
}

/// A straight-sided triangle: its corners, area and the gradients of its
/// area coordinates.
#[derive(Debug, Clone, Copy)]
pub struct Triangle {
    /// Corner positions, counter-clockwise.
    pub corners: [[f64; 2]; 3],
    /// Signed area (positive when counter-clockwise).
    pub area: f64,
    /// ∇L_i, constant on the triangle.
    pub grad_l: [[f64; 2]; 3],
}

impl Triangle {
    /// The triangle with these corners.
    pub fn new(corners: [[f64; 2]; 3]) -> Self {
        let [p0, p1, p2] = corners;
        let area = 0.5 * ((p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1]));
        // ∇L_i = (y_j − y_k, x_k − x_j) / (2A) for (i, j, k) cyclic.
        let mut grad_l = [[0.0; 2]; 3];
        for i in 0..3 {
            let (pj, pk) = (corners[(i + 1) % 3], corners[(i + 2) % 3]);
            grad_l[i] = [
                (pj[1] - pk[1]) / (2.0 * area),
                (pk[0] - pj[0]) / (2.0 * area),
            ];
        }
        Triangle {
            corners,
            area,
            grad_l,
        }
    }

    /// Area coordinates of the point `x` (all in [0, 1] when inside).
    pub fn area_coordinates(&self, x: [f64; 2]) -> [f64; 3] {
        let mut l = [0.0; 3];
        for (i, li) in l.iter_mut().enumerate() {
            let p = self.corners[(i + 1) % 3];
            *li = self.grad_l[i][0] * (x[0] - p[0]) + self.grad_l[i][1] * (x[1] - p[1]);
        }
        l
    }

    /// The point with area coordinates `l`.
    pub fn point(&self, l: [f64; 3]) -> [f64; 2] {
        let c = self.corners;
        [
            l[0] * c[0][0] + l[1] * c[1][0] + l[2] * c[2][0],
            l[0] * c[0][1] + l[1] * c[1][1] + l[2] * c[2][1],
        ]
    }

    /// P2 values and physical gradients ∇N_a at area coordinates `l`.
    pub fn p2(&self, l: [f64; 3]) -> ([f64; 6], [[f64; 2]; 6]) {
        let (n, dn) = shape(l);
        let mut g = [[0.0; 2]; 6];
        for (ga, da) in g.iter_mut().zip(&dn) {
            for i in 0..3 {
                ga[0] += da[i] * self.grad_l[i][0];
                ga[1] += da[i] * self.grad_l[i][1];
            }
        }
        (n, g)
    }
}

/// The 3-point rule (points at L = (2/3, 1/6, 1/6) and permutations),
/// exact for polynomials of degree 2: (area coordinates, weight), weights
/// summing to 1 (multiply by the area).
pub fn rule_degree2() -> [([f64; 3], f64); 3] {
    let (a, b) = (2.0 / 3.0, 1.0 / 6.0);
    [
        ([a, b, b], 1.0 / 3.0),
        ([b, a, b], 1.0 / 3.0),
        ([b, b, a], 1.0 / 3.0),
    ]
}

/// Dunavant's 6-point rule, exact for polynomials of degree 4; weights sum to 1.
pub fn rule_degree4() -> [([f64; 3], f64); 6] {
    let (a1, w1) = (0.445_948_490_915_965, 0.223_381_589_678_011);
    let (a2, w2) = (0.091_576_213_509_771, 0.109_951_743_655_322);
    let (b1, b2) = (1.0 - 2.0 * a1, 1.0 - 2.0 * a2);
    [
        ([b1, a1, a1], w1),
        ([a1, b1, a1], w1),
        ([a1, a1, b1], w1),
        ([b2, a2, a2], w2),
        ([a2, b2, a2], w2),
        ([a2, a2, b2], w2),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫_T L₀^i L₁^j L₂^k dA = 2A · i! j! k! / (i + j + k + 2)!.
    fn exact_monomial(i: u32, j: u32, k: u32) -> f64 {
        let f = |n: u32| (1..=n).map(f64::from).product::<f64>();
        2.0 * f(i) * f(j) * f(k) / f(i + j + k + 2)
    }

    #[test]
    fn rules_integrate_their_degree_exactly() {
        for (degree, rule) in [(2, rule_degree2().to_vec()), (4, rule_degree4().to_vec())] {
            for i in 0..=degree {
                for j in 0..=degree - i {
                    for k in 0..=degree - i - j {
                        let q: f64 = rule
                            .iter()
                            .map(|(l, w)| {
                                w * l[0].powi(i as i32) * l[1].powi(j as i32) * l[2].powi(k as i32)
                            })
                            .sum();
                        // Weights sum to 1, so the reference area is 1: exact / (2A) with A = 1/2.
                        let want = exact_monomial(i, j, k);
                        assert!(
                            (q - want).abs() < 1e-14,
                            "degree {degree}: {i}{j}{k}: {q} vs {want}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn p2_interpolates_quadratics_and_is_nodal() {
        let t = Triangle::new([[0.3, -0.2], [1.4, 0.1], [0.5, 0.9]]);
        assert!(t.area > 0.0);
        let nodes_l = NODE_AREA_COORDINATES;
        for (a, la) in nodes_l.iter().enumerate() {
            let (n, _) = t.p2(*la);
            for (b, nb) in n.iter().enumerate() {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((nb - want).abs() < 1e-15);
            }
        }
        // f = 1 + 2x − y + x² − 3xy + 0.5y²: reproduced with its gradient.
        let f = |p: [f64; 2]| {
            1.0 + 2.0 * p[0] - p[1] + p[0] * p[0] - 3.0 * p[0] * p[1] + 0.5 * p[1] * p[1]
        };
        let df = |p: [f64; 2]| [2.0 + 2.0 * p[0] - 3.0 * p[1], -1.0 - 3.0 * p[0] + p[1]];
        let fv: Vec<f64> = nodes_l.iter().map(|l| f(t.point(*l))).collect();
        for l in [[0.2, 0.3, 0.5], [0.7, 0.1, 0.2]] {
            let (n, g) = t.p2(l);
            let p = t.point(l);
            let v: f64 = n.iter().zip(&fv).map(|(a, b)| a * b).sum();
            let gx: f64 = g.iter().zip(&fv).map(|(a, b)| a[0] * b).sum();
            let gy: f64 = g.iter().zip(&fv).map(|(a, b)| a[1] * b).sum();
            assert!((v - f(p)).abs() < 1e-13);
            assert!((gx - df(p)[0]).abs() < 1e-12 && (gy - df(p)[1]).abs() < 1e-12);
            let back = t.area_coordinates(p);
            for i in 0..3 {
                assert!((back[i] - l[i]).abs() < 1e-14);
            }
        }
    }
}
