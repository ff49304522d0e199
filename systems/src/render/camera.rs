use glam::Vec3;
use vxn_components::{AgentBody, SUB_VIEW_SPACING_RADIANS, SceneId};

/// Where one agent's panoramic camera is: the scene, the camera's position (the agent's floor
/// position raised by its camera height) and the agent's heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PanoramaCamera {
    /// The scene the camera is in: an index into the raycasters given to the renderer.
    pub scene: SceneId,
    /// The camera's optical centre, world coordinates (y up).
    pub position: Vec3,
    /// The heading, radians: 0 faces −z, positive turns left. Sub-view `k` looks
    /// `k · 30°` further left.
    pub yaw: f32,
}

impl PanoramaCamera {
    /// The camera of an agent of `body` standing at `floor_position` in `scene` and facing
    /// `yaw`: its floor position raised by the body's camera height. Every observation, final
    /// observation and goal image places its camera so.
    pub fn standing_at(scene: SceneId, floor_position: Vec3, yaw: f32, body: &AgentBody) -> Self {
        Self {
            scene,
            position: floor_position + Vec3::Y * body.camera_height,
            yaw,
        }
    }
}

/// One sub-view's pinhole camera: an optical centre and an orthonormal basis with no roll or
/// pitch. The ray of image-plane point `(x, y)` has direction `forward + x · right + y · up`, whose
/// component along `forward` is 1, so the ray parameter of a hit is its depth along the axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ViewCamera {
    pub origin: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    /// The image plane at unit distance spans `± tan_half_fov` in x and in y.
    pub tan_half_fov: f32,
}

impl ViewCamera {
    /// The camera of sub-view `sub_view` of a panorama, for a field of view with the given
    /// half-angle tangent.
    pub fn of_sub_view(camera: &PanoramaCamera, sub_view: usize, tan_half_fov: f32) -> Self {
        let yaw = camera.yaw + sub_view as f32 * SUB_VIEW_SPACING_RADIANS;
        let (sin, cos) = yaw.sin_cos();
        Self {
            origin: camera.position,
            forward: Vec3::new(-sin, 0.0, -cos),
            right: Vec3::new(cos, 0.0, -sin),
            up: Vec3::Y,
            tan_half_fov,
        }
    }

    /// The image-plane x of the centre of pixel column `column` in an image `resolution` wide:
    /// −tan_half_fov at the left edge, +tan_half_fov at the right.
    pub fn column_x(&self, column: usize, resolution: usize) -> f32 {
        self.tan_half_fov * ((2 * column + 1) as f32 / resolution as f32 - 1.0)
    }

    /// The image-plane y of the centre of pixel row `row` (row 0 at the top) in an image
    /// `resolution` high: +tan_half_fov at the top edge, −tan_half_fov at the bottom.
    pub fn row_y(&self, row: usize, resolution: usize) -> f32 {
        self.tan_half_fov * (1.0 - (2 * row + 1) as f32 / resolution as f32)
    }

    /// The (unnormalised) ray direction through image-plane point `(x, y)`.
    pub fn direction(&self, x: f32, y: f32) -> Vec3 {
        self.forward + x * self.right + y * self.up
    }
}
