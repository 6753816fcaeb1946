//! Polylines y(x) of a section: a ground surface, a layer bottom, a phreatic surface.

/// Whether `pts` is a polyline y(x): at least one point, all finite, x strictly increasing.
pub fn is_function_of_x(pts: &[[f64; 2]]) -> bool {
    !pts.is_empty()
        && pts.iter().all(|p| p[0].is_finite() && p[1].is_finite())
        && pts.windows(2).all(|w| w[1][0] > w[0][0])
}

/// Piecewise-linear y(x) through `pts` (x strictly increasing), constant beyond the ends.
pub fn height_at(pts: &[[f64; 2]], x: f64) -> f64 {
    let last = pts.len() - 1;
    if x <= pts[0][0] {
        return pts[0][1];
    }
    if x >= pts[last][0] {
        return pts[last][1];
    }
    let i = pts.partition_point(|p| p[0] <= x);
    let (a, b) = (pts[i - 1], pts[i]);
    a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_inside_and_holds_the_end_heights_beyond() {
        let pts = [[0.0, 1.0], [2.0, 3.0], [4.0, 3.0]];
        assert_eq!(height_at(&pts, 1.0), 2.0);
        assert_eq!(height_at(&pts, -5.0), 1.0);
        assert_eq!(height_at(&pts, 9.0), 3.0);
        assert!(is_function_of_x(&pts));
        assert!(!is_function_of_x(&[[0.0, 1.0], [0.0, 2.0]]));
    }
}
