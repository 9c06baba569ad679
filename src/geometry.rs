//! Plane polygons given as coordinate arrays (`x[i]`, `y[i]`), the last vertex joined to the
//! first: the measures that the tissue, the coupling and the file readers share.

/// Signed area by the shoelace formula: positive for counter-clockwise polygons. Computed
/// relative to the first vertex, which keeps the products small (and the rounding with them)
/// far from the origin. Fewer than 3 vertices give 0.
pub fn polygon_area(x: &[f64], y: &[f64]) -> f64 {
    debug_assert_eq!(x.len(), y.len());
    let n = x.len().min(y.len());
    if n < 3 {
        return 0.0;
    }
    let (x0, y0) = (x[0], y[0]);
    let mut sum = 0.0;
    for i in 1..n - 1 {
        sum += (x[i] - x0) * (y[i + 1] - y0) - (x[i + 1] - x0) * (y[i] - y0);
    }
    0.5 * sum
}

pub fn polygon_perimeter(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len();
    (0..n)
        .map(|i| {
            let j = if i + 1 == n { 0 } else { i + 1 };
            (x[j] - x[i]).hypot(y[j] - y[i])
        })
        .sum()
}

pub fn polygon_centroid(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len();
    let (mut cx, mut cy, mut a2) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let w = x[i] * y[j] - x[j] * y[i];
        cx += w * (x[i] + x[j]);
        cy += w * (y[i] + y[j]);
        a2 += w;
    }
    (cx / (3.0 * a2), cy / (3.0 * a2))
}

/// Second moments of area about the centroid: (Ixx = int y^2, Iyy = int x^2, Ixy = int xy).
pub fn second_moments(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let (cx, cy) = polygon_centroid(x, y);
    let n = x.len();
    let (mut ixx, mut iyy, mut ixy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let (xi, yi, xj, yj) = (x[i] - cx, y[i] - cy, x[j] - cx, y[j] - cy);
        let w = xi * yj - xj * yi;
        ixx += w * (yi * yi + yi * yj + yj * yj);
        iyy += w * (xi * xi + xi * xj + xj * xj);
        ixy += w * (xi * yj + 2.0 * xi * yi + 2.0 * xj * yj + xj * yi);
    }
    (ixx / 12.0, iyy / 12.0, ixy / 24.0)
}

/// Even-odd point in polygon.
pub fn point_in_polygon(x: &[f64], y: &[f64], px: f64, py: f64) -> bool {
    let n = x.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        if (y[i] > py) != (y[j] > py) && px < (x[j] - x[i]) * (py - y[i]) / (y[j] - y[i]) + x[i] {
            inside = !inside;
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_of_a_rectangle() {
        let x = [0.0, 2.0, 2.0, 0.0];
        let y = [0.0, 0.0, 1.0, 1.0];
        assert_eq!(polygon_area(&x, &y), 2.0);
        assert_eq!(polygon_perimeter(&x, &y), 6.0);
        assert_eq!(polygon_centroid(&x, &y), (1.0, 0.5));
        let (ixx, iyy, ixy) = second_moments(&x, &y);
        // b h^3 / 12 and h b^3 / 12 for b = 2, h = 1.
        assert!((ixx - 2.0 / 12.0).abs() < 1e-15);
        assert!((iyy - 8.0 / 12.0).abs() < 1e-15);
        assert!(ixy.abs() < 1e-15);
        assert!(point_in_polygon(&x, &y, 1.0, 0.5));
        assert!(!point_in_polygon(&x, &y, 2.5, 0.5));
    }
}
