//! The camera convention of GUIDE.md §3, shared by every path and the reference.
//!
//! `w = normalize(E − T)`, `u = normalize(U × w)`, `v = w × u`. Pixel `(i, j)` is
//! sampled at its centre, row 0 at the top: `x = 2(i + ½)/W − 1`, `y = 1 − 2(j + ½)/H`.

use crate::error::{Error, Result};
use glam::{DMat4, DVec3, DVec4};
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "projection", rename_all = "lowercase")]
pub enum Projection {
    /// Orthographic with the image height in world units.
    Ortho { height: f64 },
    /// Perspective with the vertical field of view in degrees.
    Perspective { fov_deg: f64 },
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Camera {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    pub up: [f64; 3],
    #[serde(flatten)]
    pub projection: Projection,
}

/// The orthonormal frame `(u, v, w)` of a camera.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    pub eye: DVec3,
    pub u: DVec3,
    pub v: DVec3,
    pub w: DVec3,
}

impl Camera {
    pub fn new(eye: DVec3, target: DVec3, up: DVec3, projection: Projection) -> Result<Camera> {
        let c = Camera {
            eye: eye.to_array(),
            target: target.to_array(),
            up: up.to_array(),
            projection,
        };
        c.frame()?;
        match projection {
            Projection::Ortho { height } if !(height > 0.0 && height.is_finite()) => {
                return Err(Error::usage(format!(
                    "--ortho-height must be positive, got {height}"
                )))
            }
            Projection::Perspective { fov_deg } if !(fov_deg > 0.0 && fov_deg < 179.0) => {
                return Err(Error::usage(format!(
                    "--fov must be in (0, 179) degrees, got {fov_deg}"
                )))
            }
            _ => {}
        }
        Ok(c)
    }

    /// The default camera of GUIDE.md §3: orthographic, framing the bounding sphere
    /// of `bounds`, looking along −z with +y up, turned by `view = (azimuth, elevation)`
    /// degrees about the bounds' centre (azimuth about +y, then elevation).
    pub fn framing(bounds: [f64; 6], view: Option<(f64, f64)>) -> Camera {
        let (centre, r) = crate::mesh::bounding_sphere(bounds);
        // A mesh of (nearly) no extent still gets an eye distinct from its centre.
        let r = r.max(1e-12).max(1e-9 * centre.abs().max_element());
        let (az, el) = view.unwrap_or((0.0, 0.0));
        let (az, el) = (az.to_radians(), el.to_radians());
        let dir = DVec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
        let up = DVec3::new(-az.sin() * el.sin(), el.cos(), -az.cos() * el.sin());
        Camera {
            eye: (centre + dir * (2.0 * r)).to_array(),
            target: centre.to_array(),
            up: up.to_array(),
            projection: Projection::Ortho {
                height: 2.0 * r * 1.02,
            },
        }
    }

    pub fn frame(&self) -> Result<Frame> {
        let e = DVec3::from_array(self.eye);
        let t = DVec3::from_array(self.target);
        let up = DVec3::from_array(self.up);
        let w = e - t;
        if !(w.length() > 0.0) || !w.is_finite() {
            return Err(Error::usage("camera: eye and target must differ"));
        }
        let w = w.normalize();
        let u = up.cross(w);
        if !(u.length() > 1e-12 * up.length()) || !u.is_finite() {
            return Err(Error::usage(
                "camera: up must not be parallel to the view direction",
            ));
        }
        let u = u.normalize();
        Ok(Frame {
            eye: e,
            u,
            v: w.cross(u),
            w,
        })
    }

    pub fn is_ortho(&self) -> bool {
        matches!(self.projection, Projection::Ortho { .. })
    }

    /// The camera's projection onto a `width × height` image.
    pub fn view(&self, width: usize, height: usize) -> Result<View> {
        let frame = self.frame()?;
        let aspect = width as f64 / height as f64;
        // The clip scales: x_clip = sx·(u·p), y_clip = −sy·(v·p) for a point p
        // relative to the eye (divided by the view depth in perspective).
        let scale = match self.projection {
            Projection::Ortho { height: h } => [2.0 / (h * aspect), 2.0 / h],
            Projection::Perspective { fov_deg } => {
                let t = (fov_deg.to_radians() * 0.5).tan();
                [1.0 / (t * aspect), 1.0 / t]
            }
        };
        Ok(View {
            frame,
            projection: self.projection,
            width,
            height,
            aspect,
            scale,
        })
    }

    pub fn describe(&self) -> String {
        let p = |a: [f64; 3]| format!("{:.6},{:.6},{:.6}", a[0], a[1], a[2]);
        let proj = match self.projection {
            Projection::Ortho { height } => format!("--ortho-height {height:.6}"),
            Projection::Perspective { fov_deg } => format!("--fov {fov_deg:.6}"),
        };
        format!(
            "--eye {} --target {} --up {} {proj}",
            p(self.eye),
            p(self.target),
            p(self.up)
        )
    }
}

/// The one projection of a camera onto an image (GUIDE.md §3): the reference's
/// rays, the clip matrix of the legacy path and the modern path's shader inputs
/// all come from here.
#[derive(Debug, Clone, Copy)]
pub struct View {
    pub frame: Frame,
    pub projection: Projection,
    pub width: usize,
    pub height: usize,
    pub aspect: f64,
    /// Clip-space scales `(sx, sy)`: orthographic `2/(h·W/H)`, `2/h`; perspective
    /// `1/(tan(φ/2)·W/H)`, `1/tan(φ/2)`.
    pub scale: [f64; 2],
}

impl View {
    pub fn is_ortho(&self) -> bool {
        matches!(self.projection, Projection::Ortho { .. })
    }

    /// The ray through the centre of pixel `(i, j)`: origin and unit direction.
    pub fn ray(&self, i: usize, j: usize) -> (DVec3, DVec3) {
        let f = &self.frame;
        let x = 2.0 * (i as f64 + 0.5) / self.width as f64 - 1.0;
        let y = 1.0 - 2.0 * (j as f64 + 0.5) / self.height as f64;
        let aspect = self.aspect;
        match self.projection {
            Projection::Ortho { height: h } => (
                f.eye + x * (h * aspect) * 0.5 * f.u + y * (h * 0.5) * f.v,
                -f.w,
            ),
            Projection::Perspective { fov_deg } => {
                let t = (fov_deg.to_radians() * 0.5).tan();
                (
                    f.eye,
                    (-f.w + x * t * aspect * f.u + y * t * f.v).normalize(),
                )
            }
        }
    }

    /// View depths (along −w from the eye) of a point.
    pub fn depth(&self, p: DVec3) -> f64 {
        (self.frame.eye - p).dot(self.frame.w)
    }

    /// NDC per unit of image-plane offset at view depth `depth`: 1 for
    /// orthographic views, 1/depth for perspective (infinite at or behind the eye).
    fn per_offset(&self, depth: f64) -> f64 {
        match self.projection {
            Projection::Ortho { .. } => 1.0,
            Projection::Perspective { .. } if depth > 0.0 => 1.0 / depth,
            Projection::Perspective { .. } => f64::INFINITY,
        }
    }

    /// Normalized device coordinates of a point (x right, y up; the image
    /// spans −1…1), for a point in front of a perspective eye.
    pub fn ndc(&self, p: DVec3) -> [f64; 2] {
        let (f, [sx, sy]) = (&self.frame, self.scale);
        let (q, per) = (p - f.eye, self.per_offset(self.depth(p)));
        [q.dot(f.u) * sx * per, q.dot(f.v) * sy * per]
    }

    /// The largest |NDC| coordinate any point of a sphere projects to
    /// (conservative), infinite where the sphere reaches the eye plane.
    pub fn ndc_bound(&self, centre: DVec3, radius: f64) -> f64 {
        let (f, [sx, sy]) = (&self.frame, self.scale);
        let (q, per) = (centre - f.eye, self.per_offset(self.depth(centre) - radius));
        ((q.dot(f.u).abs() + radius) * sx).max((q.dot(f.v).abs() + radius) * sy) * per
    }

    /// World → Vulkan clip space, depth mapping view distance `near..far` to 0..1.
    /// Row 0 of the image is the top (Vulkan's framebuffer y runs down, so clip
    /// y = −v).
    pub fn clip_from_world(&self, near: f64, far: f64) -> DMat4 {
        let f = &self.frame;
        // View matrix: rows u, v, w; camera looks along −w.
        let view = DMat4::from_cols(
            DVec4::new(f.u.x, f.v.x, f.w.x, 0.0),
            DVec4::new(f.u.y, f.v.y, f.w.y, 0.0),
            DVec4::new(f.u.z, f.v.z, f.w.z, 0.0),
            DVec4::new(-f.u.dot(f.eye), -f.v.dot(f.eye), -f.w.dot(f.eye), 1.0),
        );
        let [sx, sy] = self.scale;
        let proj = if self.is_ortho() {
            // depth = (−z_view − near)/(far − near)
            let sz = -1.0 / (far - near);
            let tz = -near / (far - near);
            DMat4::from_cols(
                DVec4::new(sx, 0.0, 0.0, 0.0),
                DVec4::new(0.0, -sy, 0.0, 0.0),
                DVec4::new(0.0, 0.0, sz, 0.0),
                DVec4::new(0.0, 0.0, tz, 1.0),
            )
        } else {
            // z_clip = (−z·far/(far−near)) − far·near/(far−near), w_clip = −z.
            let a = far / (near - far);
            let b = far * near / (near - far);
            DMat4::from_cols(
                DVec4::new(sx, 0.0, 0.0, 0.0),
                DVec4::new(0.0, -sy, 0.0, 0.0),
                DVec4::new(0.0, 0.0, a, -1.0),
                DVec4::new(0.0, 0.0, b, 0.0),
            )
        };
        proj * view
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn views() -> Vec<View> {
        let (eye, target, up) = (
            DVec3::new(2.0, 1.5, 3.0),
            DVec3::new(0.2, 0.1, -0.3),
            DVec3::Y,
        );
        [
            Projection::Ortho { height: 2.5 },
            Projection::Perspective { fov_deg: 50.0 },
        ]
        .into_iter()
        .map(|p| {
            Camera::new(eye, target, up, p)
                .unwrap()
                .view(64, 48)
                .unwrap()
        })
        .collect()
    }

    #[test]
    fn ndc_inverts_the_pixel_rays() {
        for v in views() {
            for (i, j) in [(0, 0), (63, 47), (17, 30)] {
                let (o, d) = v.ray(i, j);
                let [x, y] = v.ndc(o + 2.7 * d);
                let want = [
                    2.0 * (i as f64 + 0.5) / 64.0 - 1.0,
                    1.0 - 2.0 * (j as f64 + 0.5) / 48.0,
                ];
                assert!((x - want[0]).abs() < 1e-12 && (y - want[1]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn ndc_bound_holds_every_point_of_the_sphere() {
        let (c, r) = (DVec3::new(0.3, -0.2, 0.1), 0.8);
        for v in views() {
            let bound = v.ndc_bound(c, r);
            assert!(bound.is_finite());
            let mut most = 0.0f64;
            for k in 0..2000 {
                // Points spread over the sphere (a spiral).
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / 2000.0;
                let a = k as f64 * 2.399_963;
                let s = (1.0 - z * z).sqrt();
                let [x, y] = v.ndc(c + r * DVec3::new(s * a.cos(), s * a.sin(), z));
                most = most.max(x.abs()).max(y.abs());
            }
            assert!(most <= bound && most > 0.5 * bound, "{most} {bound}");
            // A sphere around the eye has no bound in perspective.
            if !v.is_ortho() {
                assert_eq!(v.ndc_bound(v.frame.eye, 0.1), f64::INFINITY);
            }
        }
    }
}
