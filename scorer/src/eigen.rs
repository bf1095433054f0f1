//! Eigenvalues and the smallest eigenvector of a symmetric 3×3 matrix (a covariance), in closed form.
//!
//! The eigenvalues come from the trigonometric solution of the characteristic cubic, the eigenvector
//! of the smallest one from the largest cross product of two rows of (A − λ₁I) (Eberly's "robust
//! eigensolver"; Open3D's `FastEigen3x3` is the same idea). That is about three times faster than an
//! iterative solver. When λ₁ and λ₂ are too close for the cross products to be trusted (a spherical
//! or degenerate neighbourhood), nalgebra's `SymmetricEigen` answers instead.

use glam::DVec3;

/// A symmetric 3×3 matrix as its six distinct entries: xx, xy, xz, yy, yz, zz.
pub type Sym3 = [f64; 6];

/// Eigen-decomposition result: ascending eigenvalues and the unit eigenvector of the smallest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eigen3 {
    /// λ₁ ≤ λ₂ ≤ λ₃.
    pub values: [f64; 3],
    /// Unit eigenvector of λ₁ (sign arbitrary).
    pub smallest: DVec3,
}

/// Decomposes a symmetric matrix. Returns `None` only for non-finite input.
pub fn eigen_sym3(a: &Sym3) -> Option<Eigen3> {
    if a.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if scale == 0.0 {
        return Some(Eigen3 {
            values: [0.0; 3],
            smallest: DVec3::Z,
        });
    }
    // Work on A / scale so that every entry is at most 1.
    let m = a.map(|x| x / scale);
    let (a00, a01, a02, a11, a12, a22) = (m[0], m[1], m[2], m[3], m[4], m[5]);
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let q = (a00 + a11 + a22) / 3.0;
    let p2 = (a00 - q).powi(2) + (a11 - q).powi(2) + (a22 - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p < 1e-12 {
        // A multiple of the identity: any vector will do.
        return Some(Eigen3 {
            values: [q * scale; 3],
            smallest: DVec3::Z,
        });
    }
    let b = [
        (a00 - q) / p,
        a01 / p,
        a02 / p,
        (a11 - q) / p,
        a12 / p,
        (a22 - q) / p,
    ];
    let det = b[0] * (b[3] * b[5] - b[4] * b[4]) - b[1] * (b[1] * b[5] - b[4] * b[2])
        + b[2] * (b[1] * b[4] - b[3] * b[2]);
    let r = (det / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let l3 = q + 2.0 * p * phi.cos();
    let l1 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let l2 = 3.0 * q - l1 - l3;
    let mut values = [l1, l2, l3];
    values.sort_by(f64::total_cmp);
    let l1 = values[0];
    let r0 = DVec3::new(a00 - l1, a01, a02);
    let r1 = DVec3::new(a01, a11 - l1, a12);
    let r2 = DVec3::new(a02, a12, a22 - l1);
    let c = [r0.cross(r1), r0.cross(r2), r1.cross(r2)];
    let (best, n2) = c
        .iter()
        .map(|v| (*v, v.length_squared()))
        .max_by(|x, y| x.1.total_cmp(&y.1))?;
    // The cross products have size ~ (λ₂−λ₁)(λ₃−λ₁); below this the direction is noise.
    let gap = (values[1] - l1) * (values[2] - l1);
    if n2 <= 1e-20 || gap < 1e-9 {
        return nalgebra_fallback(a);
    }
    Some(Eigen3 {
        values: values.map(|v| v * scale),
        smallest: best / n2.sqrt(),
    })
}

fn nalgebra_fallback(a: &Sym3) -> Option<Eigen3> {
    let m = nalgebra::Matrix3::new(a[0], a[1], a[2], a[1], a[3], a[4], a[2], a[4], a[5]);
    let e = nalgebra::SymmetricEigen::new(m);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
    let v = e.eigenvectors.column(idx[0]);
    let smallest = DVec3::new(v[0], v[1], v[2]).normalize_or(DVec3::Z);
    Some(Eigen3 {
        values: idx.map(|i| e.eigenvalues[i]),
        smallest,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn reference(a: &Sym3) -> Eigen3 {
        nalgebra_fallback(a).unwrap()
    }

    #[test]
    fn a_flat_disc_has_its_normal_as_the_smallest() {
        // Points spread in a plane tilted 30° about x: the normal is (0, −sin 30°, cos 30°).
        let n = DVec3::new(0.0, -(30f64.to_radians().sin()), 30f64.to_radians().cos());
        let u = DVec3::X;
        let v = n.cross(u);
        let mut c = [0.0; 6];
        for (du, dv, dn) in [
            (1.0, 0.0, 0.01),
            (-1.0, 0.0, 0.01),
            (0.0, 0.7, -0.01),
            (0.0, -0.7, -0.01),
        ] {
            let p: DVec3 = u * du + v * dv + n * dn;
            c[0] += p.x * p.x;
            c[1] += p.x * p.y;
            c[2] += p.x * p.z;
            c[3] += p.y * p.y;
            c[4] += p.y * p.z;
            c[5] += p.z * p.z;
        }
        let e = eigen_sym3(&c).unwrap();
        assert!(e.smallest.dot(n).abs() > 1.0 - 1e-12, "{}", e.smallest);
        assert!(
            (e.values[0] - 4e-4).abs() < 1e-12 && (e.values[2] - 2.0).abs() < 1e-12,
            "{:?}",
            e.values
        );
    }

    #[test]
    fn degenerate_matrices_still_answer() {
        for a in [
            [0.0; 6],
            [2.0, 0.0, 0.0, 2.0, 0.0, 2.0],
            [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
        ] {
            let e = eigen_sym3(&a).unwrap();
            assert!((e.smallest.length() - 1.0).abs() < 1e-9);
        }
        assert!(eigen_sym3(&[f64::NAN, 0.0, 0.0, 1.0, 0.0, 1.0]).is_none());
    }

    proptest! {
        #[test]
        fn agrees_with_nalgebra_on_covariances(
            pts in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -0.2f64..0.2), 3..40),
            scale in 1e-3f64..1e3,
        ) {
            let mut c = [0.0; 6];
            for (x, y, z) in &pts {
                let (x, y, z) = (x * scale, y * scale, z * scale);
                c[0] += x * x; c[1] += x * y; c[2] += x * z;
                c[3] += y * y; c[4] += y * z; c[5] += z * z;
            }
            let got = eigen_sym3(&c).unwrap();
            let want = reference(&c);
            let top = want.values[2].abs().max(1e-300);
            for i in 0..3 {
                prop_assert!((got.values[i] - want.values[i]).abs() <= 1e-9 * top,
                    "λ{}: {} vs {}", i + 1, got.values[i], want.values[i]);
            }
            // The eigenvector is defined only when λ₁ stands apart from λ₂.
            if want.values[1] - want.values[0] > 1e-3 * top {
                let cos = got.smallest.dot(want.smallest).abs();
                prop_assert!(cos > 1.0 - 1e-9, "cos {cos}");
            }
        }
    }
}
