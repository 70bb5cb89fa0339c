//! Perspective pinhole camera with the reference's conventions: a full-angle field of view
//! applied to a chosen image axis, image x to the right (Mitsuba's look-at frame has local x
//! pointing left, which its film flips), pixel (0, 0) at the top left, rows going down.

use glam::Vec3;
use std::fmt;

/// The largest image side, and the largest image, a scene may ask for.
pub const MAX_SIDE: u32 = 16_384;
pub const MAX_PIXELS: u64 = 1 << 26;

/// Why camera parameters from a scene description cannot make a camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraError {
    /// The target is the eye position.
    TargetAtOrigin,
    /// `up` is zero or (nearly) parallel to the view direction, so it picks no image axis.
    UpAlongView,
    /// The full-angle field of view, in degrees, is not strictly between 0 and 180.
    Fov(f32),
    /// The width is 0 or above [`MAX_SIDE`].
    Width(u64),
    /// The height is 0 or above [`MAX_SIDE`].
    Height(u64),
    /// The image has more than [`MAX_PIXELS`] pixels.
    Pixels(u64),
}

/// The camera parameter a [`CameraError`] is about, for a loader to point at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraField {
    Target,
    Up,
    Fov,
    Width,
    Height,
}

impl CameraError {
    /// The parameter to blame (the width for too many pixels).
    pub fn field(&self) -> CameraField {
        match self {
            CameraError::TargetAtOrigin => CameraField::Target,
            CameraError::UpAlongView => CameraField::Up,
            CameraError::Fov(_) => CameraField::Fov,
            CameraError::Width(_) | CameraError::Pixels(_) => CameraField::Width,
            CameraError::Height(_) => CameraField::Height,
        }
    }
}

impl fmt::Display for CameraError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CameraError::TargetAtOrigin => write!(f, "the target is the camera's origin"),
            CameraError::UpAlongView => {
                write!(f, "up must not be zero or parallel to the view direction")
            }
            CameraError::Fov(fov) => write!(
                f,
                "the field of view is {fov}; it must lie strictly between 0 and 180 degrees"
            ),
            CameraError::Width(n) => write!(f, "the width is {n}; it must be 1 to {MAX_SIDE}"),
            CameraError::Height(n) => write!(f, "the height is {n}; it must be 1 to {MAX_SIDE}"),
            CameraError::Pixels(n) => {
                write!(f, "the image has {n} pixels; the limit is {MAX_PIXELS}")
            }
        }
    }
}

impl std::error::Error for CameraError {}

/// An image size a scene may ask for, as the camera stores it.
pub fn image_size(width: u64, height: u64) -> Result<(u32, u32), CameraError> {
    let side = 1..=u64::from(MAX_SIDE);
    if !side.contains(&width) {
        return Err(CameraError::Width(width));
    }
    if !side.contains(&height) {
        return Err(CameraError::Height(height));
    }
    if width * height > MAX_PIXELS {
        return Err(CameraError::Pixels(width * height));
    }
    Ok((width as u32, height as u32))
}

/// Which image dimension the field of view applies to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    /// Horizontal.
    X,
    /// Vertical.
    Y,
    /// The smaller of the two dimensions.
    Smaller,
    /// The larger of the two dimensions.
    Larger,
    /// The image diagonal.
    Diagonal,
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// Eye position.
    pub origin: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    tan_x: f32,
    tan_y: f32,
    /// What it was built from, so that it can be rebuilt at another size.
    target: Vec3,
    up_hint: Vec3,
    fov_deg: f32,
    axis: FovAxis,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Camera {
    /// A camera at `origin` looking at `target`, with `up` roughly up and a full-angle field of
    /// view of `fov_deg` degrees along `axis`.
    pub fn look_at(
        origin: Vec3,
        target: Vec3,
        up: Vec3,
        fov_deg: f32,
        axis: FovAxis,
        width: u32,
        height: u32,
    ) -> Camera {
        let up_hint = up;
        let forward = (target - origin).normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        let t = (fov_deg.to_radians() * 0.5).tan();
        let (w, h) = (width as f32, height as f32);
        let along_x = match axis {
            FovAxis::X => true,
            FovAxis::Y => false,
            FovAxis::Smaller => width <= height,
            FovAxis::Larger => width >= height,
            FovAxis::Diagonal => {
                let diag = (w * w + h * h).sqrt();
                return Camera {
                    origin,
                    right,
                    up,
                    forward,
                    tan_x: t * w / diag,
                    tan_y: t * h / diag,
                    target,
                    up_hint,
                    fov_deg,
                    axis,
                    width,
                    height,
                };
            }
        };
        let (tan_x, tan_y) = if along_x {
            (t, t * h / w)
        } else {
            (t * w / h, t)
        };
        Camera {
            origin,
            right,
            up,
            forward,
            tan_x,
            tan_y,
            target,
            up_hint,
            fov_deg,
            axis,
            width,
            height,
        }
    }

    /// [`Camera::look_at`] of parameters from a scene description, which may be wrong: the
    /// target must differ from the origin, `up` must pick an image axis (the sine of its angle
    /// to the view direction at least 1e-4, so that the image axes are well conditioned in f32),
    /// the field of view lie strictly between 0 and 180 degrees and the size pass
    /// [`image_size`]. Checked in that order.
    pub fn checked(
        origin: Vec3,
        target: Vec3,
        up: Vec3,
        fov_deg: f32,
        axis: FovAxis,
        (width, height): (u64, u64),
    ) -> Result<Camera, CameraError> {
        let forward = target - origin;
        if forward.length_squared() == 0.0 {
            return Err(CameraError::TargetAtOrigin);
        }
        if up.length_squared() == 0.0 || forward.normalize().cross(up.normalize()).length() < 1e-4 {
            return Err(CameraError::UpAlongView);
        }
        if !(fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(CameraError::Fov(fov_deg));
        }
        let (width, height) = image_size(width, height)?;
        Ok(Camera::look_at(
            origin, target, up, fov_deg, axis, width, height,
        ))
    }

    /// The same view at another image size: the field of view stays on its
    /// axis, so the picture is cropped or extended, never stretched.
    pub fn with_size(&self, width: u32, height: u32) -> Camera {
        Camera::look_at(
            self.origin,
            self.target,
            self.up_hint,
            self.fov_deg,
            self.axis,
            width,
            height,
        )
    }

    /// The same view of the scene scaled by `s` about the origin: eye and target scaled,
    /// the field of view (scale-free) kept.
    pub fn scaled(&self, s: f32) -> Camera {
        Camera::look_at(
            self.origin * s,
            self.target * s,
            self.up_hint,
            self.fov_deg,
            self.axis,
            self.width,
            self.height,
        )
    }

    /// The point the camera looks at.
    pub fn target(&self) -> Vec3 {
        self.target
    }

    /// The `up` it was built with (not orthogonalised).
    pub fn up_hint(&self) -> Vec3 {
        self.up_hint
    }

    /// The full-angle field of view in degrees, and the image axis it applies to.
    pub fn fov(&self) -> (f32, FovAxis) {
        (self.fov_deg, self.axis)
    }

    /// The unit image axes: right, up, and the view direction.
    pub fn axes(&self) -> (Vec3, Vec3, Vec3) {
        (self.right, self.up, self.forward)
    }

    /// Tangents of the half fields of view along x and y.
    pub fn tangents(&self) -> (f32, f32) {
        (self.tan_x, self.tan_y)
    }

    /// Unit direction through film position (px, py) ∈ [0, W] × [0, H].
    pub fn direction(&self, px: f32, py: f32) -> Vec3 {
        let x = (2.0 * px / self.width as f32 - 1.0) * self.tan_x;
        let y = (1.0 - 2.0 * py / self.height as f32) * self.tan_y;
        (self.right * x + self.up * y + self.forward).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrong_parameters_are_refused_in_order() {
        let check = |target: Vec3, up: Vec3, fov: f32, size: (u64, u64)| {
            Camera::checked(Vec3::Z, target, up, fov, FovAxis::X, size).map(|c| (c.width, c.height))
        };
        let (t, up, fov) = (Vec3::ZERO, Vec3::Y, 40.0);
        assert_eq!(check(t, up, fov, (16_384, 4096)), Ok((16_384, 4096)));
        assert_eq!(check(t, up, fov, (1, 1)), Ok((1, 1)));
        assert_eq!(
            check(Vec3::Z, Vec3::ZERO, 0.0, (0, 0)),
            Err(CameraError::TargetAtOrigin)
        );
        assert_eq!(
            check(t, Vec3::ZERO, fov, (1, 1)),
            Err(CameraError::UpAlongView)
        );
        assert_eq!(
            check(t, Vec3::new(0.0, 5e-5, 1.0), fov, (1, 1)),
            Err(CameraError::UpAlongView)
        );
        assert_eq!(check(t, Vec3::new(0.0, 2e-4, 1.0), fov, (1, 1)), Ok((1, 1)));
        assert_eq!(check(t, up, 180.0, (0, 1)), Err(CameraError::Fov(180.0)));
        assert!(matches!(
            check(t, up, f32::NAN, (1, 1)),
            Err(CameraError::Fov(_))
        ));
        assert_eq!(check(t, up, fov, (0, 1)), Err(CameraError::Width(0)));
        assert_eq!(
            check(t, up, fov, (1, 16_385)),
            Err(CameraError::Height(16_385))
        );
        assert_eq!(
            check(t, up, fov, (16_384, 4097)),
            Err(CameraError::Pixels(16_384 * 4097))
        );
        assert_eq!(CameraError::Pixels(1).field(), CameraField::Width);
    }

    #[test]
    fn matches_reference_formula() {
        let cam = Camera::look_at(
            Vec3::new(0.0, 0.0, 3.9),
            Vec3::new(0.0, 0.0, 2.9),
            Vec3::Y,
            39.3077,
            FovAxis::Smaller,
            256,
            256,
        );
        let t = (39.3077f32.to_radians() / 2.0).tan();
        for &(px, py) in &[(0.0, 0.0), (128.0, 128.0), (200.5, 17.25), (256.0, 256.0)] {
            let expected = Vec3::new(
                (2.0 * px / 256.0 - 1.0) * t,
                (1.0 - 2.0 * py / 256.0) * t,
                -1.0,
            )
            .normalize();
            assert!((cam.direction(px, py) - expected).length() < 1e-6);
        }
    }
}
