//! The math functions the generated code calls: std's by default, libm's
//! with the `libm` feature (for `no_std`; it wins when both are on).
//! Angles are in radians. Each is `#[inline(always)]`, so a call costs
//! what the function it forwards to costs.

/// The square root √x (NaN for x < 0).
#[inline(always)]
pub fn sqrt(x: f64) -> f64 {
    #[cfg(not(feature = "libm"))]
    return x.sqrt();
    #[cfg(feature = "libm")]
    return libm::sqrt(x);
}

/// The sine of x (radians).
#[inline(always)]
pub fn sin(x: f64) -> f64 {
    #[cfg(not(feature = "libm"))]
    return x.sin();
    #[cfg(feature = "libm")]
    return libm::sin(x);
}

/// The cosine of x (radians).
#[inline(always)]
pub fn cos(x: f64) -> f64 {
    #[cfg(not(feature = "libm"))]
    return x.cos();
    #[cfg(feature = "libm")]
    return libm::cos(x);
}

/// The tangent of x (radians).
#[inline(always)]
pub fn tan(x: f64) -> f64 {
    #[cfg(not(feature = "libm"))]
    return x.tan();
    #[cfg(feature = "libm")]
    return libm::tan(x);
}

/// The arcsine of x, radians in [−π/2, π/2] (NaN outside [−1, 1]).
#[inline(always)]
pub fn asin(x: f64) -> f64 {
    #[cfg(not(feature = "libm"))]
    return x.asin();
    #[cfg(feature = "libm")]
    return libm::asin(x);
}

/// The arccosine of x, radians in [0, π] (NaN outside [−1, 1]).
#[inline(always)]
pub fn acos(x: f64) -> f64 {
    #[cfg(not(feature = "libm"))]
    return x.acos();
    #[cfg(feature = "libm")]
    return libm::acos(x);
}

/// The arctangent of x, radians in (−π/2, π/2).
#[inline(always)]
pub fn atan(x: f64) -> f64 {
    #[cfg(not(feature = "libm"))]
    return x.atan();
    #[cfg(feature = "libm")]
    return libm::atan(x);
}

/// eˣ.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    #[cfg(not(feature = "libm"))]
    return x.exp();
    #[cfg(feature = "libm")]
    return libm::exp(x);
}

/// The natural logarithm ln x (NaN for x < 0, −∞ at 0).
#[inline(always)]
pub fn log(x: f64) -> f64 {
    #[cfg(not(feature = "libm"))]
    return x.ln();
    #[cfg(feature = "libm")]
    return libm::log(x);
}

/// (sin x, cos x) of one argument with one call (radians).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    #[cfg(not(feature = "libm"))]
    return x.sin_cos();
    #[cfg(feature = "libm")]
    return libm::sincos(x);
}
