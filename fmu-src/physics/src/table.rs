//! A piecewise-linear table y(x), with the exact integral of its interpolant.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table1D {
    x: Vec<f64>,
    y: Vec<f64>,
}

impl Table1D {
    /// A table from breakpoints; `x` strictly increasing, all values finite, at least 2 points.
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Result<Self, String> {
        if x.len() != y.len() || x.len() < 2 {
            return Err(format!("a table needs at least 2 points and as many x as y (got {} and {})", x.len(), y.len()));
        }
        if x.iter().chain(&y).any(|v| !v.is_finite()) {
            return Err("a table value is not finite".into());
        }
        if let Some(w) = x.windows(2).find(|w| w[1] <= w[0]) {
            return Err(format!("table x values must increase strictly ({} is followed by {})", w[0], w[1]));
        }
        Ok(Table1D { x, y })
    }

    pub fn x(&self) -> &[f64] {
        &self.x
    }
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// Index i of the segment [x_i, x_{i+1}] holding `x` (the end segments extend outwards).
    fn segment(&self, x: f64) -> usize {
        let n = self.x.len();
        self.x[1..n - 1].partition_point(|&b| b <= x)
    }

    /// Linear interpolation; outside the breakpoints the end value is held.
    pub fn eval(&self, x: f64) -> f64 {
        let n = self.x.len();
        if x <= self.x[0] {
            return self.y[0];
        }
        if x >= self.x[n - 1] {
            return self.y[n - 1];
        }
        let i = self.segment(x);
        let (x0, x1, y0, y1) = (self.x[i], self.x[i + 1], self.y[i], self.y[i + 1]);
        y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    }

    /// The slope at `x` (0 outside the breakpoints).
    pub fn slope(&self, x: f64) -> f64 {
        let n = self.x.len();
        if x < self.x[0] || x > self.x[n - 1] {
            return 0.0;
        }
        let i = self.segment(x).min(n - 2);
        (self.y[i + 1] - self.y[i]) / (self.x[i + 1] - self.x[i])
    }

    /// ∫_a^b y(x) dx of the interpolant (exact: trapezoids between breakpoints).
    pub fn integral(&self, a: f64, b: f64) -> f64 {
        if b < a {
            return -self.integral(b, a);
        }
        // The trapezoids over a, the breakpoints strictly between a and b, and b, summed in that
        // order from -0.0 (as `Iterator::sum` does): no list of the points is made, since the
        // Battery and the Controller integrate every step.
        let (mut sum, mut x0, mut y0) = (-0.0, a, self.eval(a));
        for &x1 in self.x.iter().filter(|&&x| x > a && x < b).chain(std::iter::once(&b)) {
            let y1 = self.eval(x1);
            sum += 0.5 * (y0 + y1) * (x1 - x0);
            (x0, y0) = (x1, y1);
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_holds_ends() {
        let t = Table1D::new(vec![0.0, 1.0, 3.0], vec![1.0, 3.0, 2.0]).unwrap();
        assert_eq!(t.eval(-1.0), 1.0);
        assert_eq!(t.eval(0.5), 2.0);
        assert_eq!(t.eval(2.0), 2.5);
        assert_eq!(t.eval(5.0), 2.0);
        assert_eq!(t.slope(2.0), -0.5);
        // the slope is the segment's from the first breakpoint on, and 0 outside
        assert_eq!((t.slope(0.0), t.slope(0.5), t.slope(3.0)), (2.0, 2.0, -0.5));
        assert_eq!((t.slope(-1e-9), t.slope(-1.0), t.slope(3.5)), (0.0, 0.0, 0.0));
    }

    #[test]
    fn integral_is_exact_across_breakpoints() {
        let t = Table1D::new(vec![0.0, 1.0, 3.0], vec![1.0, 3.0, 2.0]).unwrap();
        // 0..1: trapezoid (1+3)/2 = 2; 1..3: (3+2)/2*2 = 5
        assert!((t.integral(0.0, 3.0) - 7.0).abs() < 1e-15);
        assert!((t.integral(3.0, 0.0) + 7.0).abs() < 1e-15);
        // 0.5..2: (2+3)/2*0.5 + (3+2.5)/2*1 = 1.25 + 2.75
        assert!((t.integral(0.5, 2.0) - 4.0).abs() < 1e-15);
    }

    #[test]
    fn integral_is_the_point_lists_sum_bit_for_bit() {
        // the sum as it was written before the list went: every window of [a, inside.., b]
        fn with_list(t: &Table1D, a: f64, b: f64) -> f64 {
            if b < a {
                return -with_list(t, b, a);
            }
            let mut points = vec![a];
            points.extend(t.x().iter().copied().filter(|&x| x > a && x < b));
            points.push(b);
            points.windows(2).map(|w| 0.5 * (t.eval(w[0]) + t.eval(w[1])) * (w[1] - w[0])).sum()
        }
        let t = Table1D::new(vec![-1.0, 0.0, 0.3, 1.0, 3.0], vec![0.0, -0.0, 2.5, -1.0, 0.0]).unwrap();
        let at = [-2.0, -1.0, -0.5, -0.0, 0.0, 1e-300, 0.1, 0.3, 0.7, 1.0, 2.2, 3.0, 4.0];
        for &a in &at {
            for &b in &at {
                assert_eq!(t.integral(a, b).to_bits(), with_list(&t, a, b).to_bits(), "a = {a}, b = {b}");
            }
        }
    }

    #[test]
    fn rejects_bad_tables() {
        assert!(Table1D::new(vec![0.0], vec![1.0]).is_err());
        assert!(Table1D::new(vec![0.0, 0.0], vec![1.0, 2.0]).is_err());
        assert!(Table1D::new(vec![0.0, f64::NAN], vec![1.0, 2.0]).is_err());
    }
}
