use image::{Rgb, RgbImage};
use vxn_components::SUB_VIEW_COUNT;

use super::panorama_buffers::PanoramaBuffers;

/// Stops of the depth colour map (viridis, sRGB): near is dark purple, far is yellow.
const DEPTH_COLOURS: [[f32; 3]; 5] = [
    [68.0, 1.0, 84.0],
    [59.0, 82.0, 139.0],
    [33.0, 145.0, 140.0],
    [94.0, 201.0, 98.0],
    [253.0, 231.0, 37.0],
];

/// One agent's panorama as a picture: its 12 RGB sub-views side by side (sub-view 0, the
/// heading, on the left; each next one looks 30° further left), above its 12 depth sub-views
/// in a colour map from dark purple at 0 m to yellow at `depth_max`. A modality that is off is
/// left out; sub-views of different resolutions are placed in equally wide columns.
pub fn panorama_strip(buffers: &PanoramaBuffers, agent: usize, depth_max: f32) -> RgbImage {
    let (rgb_resolution, depth_resolution) = (buffers.rgb_resolution(), buffers.depth_resolution());
    let column_width = rgb_resolution.max(depth_resolution);
    let mut image = RgbImage::new(
        (SUB_VIEW_COUNT * column_width) as u32,
        (rgb_resolution + depth_resolution) as u32,
    );
    for sub_view in 0..SUB_VIEW_COUNT {
        let left = sub_view * column_width;
        let rgb = buffers.rgb_view(agent, sub_view);
        for row in 0..rgb_resolution {
            for column in 0..rgb_resolution {
                let start = (row * rgb_resolution + column) * 3;
                let colour = Rgb([rgb[start], rgb[start + 1], rgb[start + 2]]);
                image.put_pixel((left + column) as u32, row as u32, colour);
            }
        }
        let depth = buffers.depth_view(agent, sub_view);
        for row in 0..depth_resolution {
            for column in 0..depth_resolution {
                let colour = colour_map(depth[row * depth_resolution + column] / depth_max);
                image.put_pixel(
                    (left + column) as u32,
                    (rgb_resolution + row) as u32,
                    colour,
                );
            }
        }
    }
    image
}

/// The colour map of depth pictures (and of other scalar pictures): dark purple at 0 through
/// blue and green to yellow at 1; `fraction` is clamped to [0, 1].
pub fn colour_map(fraction: f32) -> Rgb<u8> {
    let scaled = fraction.clamp(0.0, 1.0) * (DEPTH_COLOURS.len() - 1) as f32;
    let lower = (scaled as usize).min(DEPTH_COLOURS.len() - 2);
    let blend = scaled - lower as f32;
    let [a, b] = [DEPTH_COLOURS[lower], DEPTH_COLOURS[lower + 1]];
    Rgb(std::array::from_fn(|channel| {
        (a[channel] + blend * (b[channel] - a[channel])).round() as u8
    }))
}
