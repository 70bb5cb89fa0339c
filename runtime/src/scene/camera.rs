//! Perspective pinhole camera with the reference's conventions: a full-angle field of view
//! applied to a chosen image axis, image x to the right (Mitsuba's look-at frame has local x
//! pointing left, which its film flips), pixel (0, 0) at the top left, rows going down.

use glam::Vec3;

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
