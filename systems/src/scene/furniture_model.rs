use glam::Vec3;
use vxn_components::{InstanceId, ObjectCategory, SemanticClass, TriangleLabel};

use super::materials::Surface;
use super::mesh_builder::{Axis, BoundingBox, MeshBuilder, Placement};

/// Height of a sofa's or armchair's seat surface, where cushions rest.
pub(crate) const SEAT_HEIGHT: f32 = 0.47;
/// Depth of a sofa's or armchair's back rest.
pub(crate) const SEAT_BACK_DEPTH: f32 = 0.2;
/// Width of a sofa's or armchair's arm rests.
pub(crate) const SEAT_ARM_WIDTH: f32 = 0.16;
/// Height of the top of a bed's duvet.
pub(crate) const DUVET_TOP: f32 = 0.58;
/// Depth of the strip at a bed's head covered by the headboard and pillows.
pub(crate) const PILLOW_DEPTH: f32 = 0.47;

/// A kind of furniture and how it is built from primitives. Every model is built in its own frame
/// inside the box [−w/2, w/2] × [0, h] × [−d/2, d/2] for its size (w, h, d); its back faces −z
/// (against a wall) and its front +z.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Model {
    DiningChair,
    OfficeChair,
    Table,
    Desk,
    Picture,
    Cabinet,
    WallCabinet,
    Bookshelf,
    Cushion,
    Sofa,
    Armchair,
    Bench,
    Bed,
    ChestOfDrawers,
    Plant,
    VanitySink,
    KitchenSink,
    UtilitySink,
    Toilet,
    Stool,
    Towel,
    Television,
    WallTelevision,
    Shower,
    Bathtub,
    Counter,
    Fireplace,
    Treadmill,
    ExerciseBike,
    DumbbellRack,
    ClothesRack,
    LaundryBasket,
}

impl Model {
    /// The object category instances of this model belong to.
    pub fn category(self) -> ObjectCategory {
        use ObjectCategory as Category;
        match self {
            Model::DiningChair | Model::OfficeChair => Category::Chair,
            Model::Table | Model::Desk => Category::Table,
            Model::Picture => Category::Picture,
            Model::Cabinet | Model::WallCabinet | Model::Bookshelf => Category::Cabinet,
            Model::Cushion => Category::Cushion,
            Model::Sofa => Category::Sofa,
            Model::Armchair | Model::Bench => Category::Seating,
            Model::Bed => Category::Bed,
            Model::ChestOfDrawers => Category::ChestOfDrawers,
            Model::Plant => Category::Plant,
            Model::VanitySink | Model::KitchenSink | Model::UtilitySink => Category::Sink,
            Model::Toilet => Category::Toilet,
            Model::Stool => Category::Stool,
            Model::Towel => Category::Towel,
            Model::Television | Model::WallTelevision => Category::TvMonitor,
            Model::Shower => Category::Shower,
            Model::Bathtub => Category::Bathtub,
            Model::Counter => Category::Counter,
            Model::Fireplace => Category::Fireplace,
            Model::Treadmill | Model::ExerciseBike | Model::DumbbellRack => Category::GymEquipment,
            Model::ClothesRack | Model::LaundryBasket => Category::Clothes,
        }
    }

    /// Adds the model at `size`, moved into the world by `placement`, to `mesh`, every triangle
    /// labelled with the model's category and `instance`.
    pub fn build(
        self,
        size: Vec3,
        placement: &Placement,
        instance: InstanceId,
        mesh: &mut MeshBuilder,
    ) {
        let mut parts = Parts {
            mesh,
            placement: *placement,
            class: SemanticClass::Object(self.category()),
            instance,
        };
        let extent = Extent::of(size);
        match self {
            Model::DiningChair => dining_chair(&mut parts, extent),
            Model::OfficeChair => office_chair(&mut parts, extent),
            Model::Table => table(&mut parts, extent),
            Model::Desk => desk(&mut parts, extent),
            Model::Picture => picture(&mut parts, extent),
            Model::Cabinet => cabinet(&mut parts, extent),
            Model::WallCabinet => wall_cabinet(&mut parts, extent),
            Model::Bookshelf => bookshelf(&mut parts, extent),
            Model::Cushion => cushion(&mut parts, extent),
            Model::Sofa => upholstered_seat(&mut parts, extent, Surface::SofaUpholstery),
            Model::Armchair => upholstered_seat(&mut parts, extent, Surface::SeatingLeather),
            Model::Bench => bench(&mut parts, extent),
            Model::Bed => bed(&mut parts, extent),
            Model::ChestOfDrawers => chest_of_drawers(&mut parts, extent),
            Model::Plant => plant(&mut parts, extent),
            Model::VanitySink => vanity_sink(&mut parts, extent),
            Model::KitchenSink => kitchen_sink(&mut parts, extent),
            Model::UtilitySink => utility_sink(&mut parts, extent),
            Model::Toilet => toilet(&mut parts, extent),
            Model::Stool => stool(&mut parts, extent),
            Model::Towel => towel(&mut parts, extent),
            Model::Television => television(&mut parts, extent),
            Model::WallTelevision => wall_television(&mut parts, extent),
            Model::Shower => shower(&mut parts, extent),
            Model::Bathtub => bathtub(&mut parts, extent),
            Model::Counter => counter(&mut parts, extent),
            Model::Fireplace => fireplace(&mut parts, extent),
            Model::Treadmill => treadmill(&mut parts, extent),
            Model::ExerciseBike => exercise_bike(&mut parts, extent),
            Model::DumbbellRack => dumbbell_rack(&mut parts, extent),
            Model::ClothesRack => clothes_rack(&mut parts, extent),
            Model::LaundryBasket => laundry_basket(&mut parts, extent),
        }
    }
}

/// A model's size in its own frame: width w and height h, and the half width x and half depth z
/// its primitives are placed by (the model fills [−x, x] × [0, h] × [−z, z]).
#[derive(Clone, Copy, Debug)]
struct Extent {
    w: f32,
    h: f32,
    x: f32,
    z: f32,
}

impl Extent {
    fn of(size: Vec3) -> Self {
        Self {
            w: size.x,
            h: size.y,
            x: 0.5 * size.x,
            z: 0.5 * size.z,
        }
    }
}

fn dining_chair(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    let seat = 0.46_f32.min(0.5 * h);
    legs(parts, x, z, 0.04, seat - 0.04, Surface::ChairWood);
    parts.cuboid([-x, seat - 0.04, -z], [x, seat, z], Surface::ChairWood);
    parts.cuboid([-x, seat, -z], [x, h, -z + 0.05], Surface::ChairWood);
}

fn office_chair(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    let seat = 0.48_f32.min(0.5 * h);
    parts.cylinder([-x, 0.0, -z], [x, 0.06, z], Axis::Y, Surface::Chrome);
    parts.cylinder(
        [-0.03, 0.06, -0.03],
        [0.03, seat - 0.06, 0.03],
        Axis::Y,
        Surface::Chrome,
    );
    parts.cuboid(
        [-x + 0.03, seat - 0.06, -z + 0.03],
        [x - 0.03, seat, z - 0.03],
        Surface::ChairWood,
    );
    parts.cuboid(
        [-x + 0.05, seat, -z],
        [x - 0.05, h, -z + 0.06],
        Surface::ChairWood,
    );
}

fn table(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid([-x, h - 0.04, -z], [x, h, z], Surface::TableWood);
    legs(
        parts,
        x - 0.03,
        z - 0.03,
        0.06,
        h - 0.04,
        Surface::TableWood,
    );
}

fn desk(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid([-x, h - 0.04, -z], [x, h, z], Surface::TableWood);
    parts.cuboid(
        [-x + 0.02, 0.0, -z + 0.02],
        [-x + 0.42, h - 0.04, z - 0.02],
        Surface::TableWood,
    );
    for drawer in 0..3 {
        let y = 0.15 + drawer as f32 * 0.22;
        parts.cuboid(
            [-x + 0.17, y, z - 0.02],
            [-x + 0.27, y + 0.02, z - 0.005],
            Surface::Chrome,
        );
    }
    parts.cuboid(
        [x - 0.08, 0.0, -z + 0.03],
        [x - 0.03, h - 0.04, -z + 0.08],
        Surface::TableWood,
    );
    parts.cuboid(
        [x - 0.08, 0.0, z - 0.08],
        [x - 0.03, h - 0.04, z - 0.03],
        Surface::TableWood,
    );
}

fn picture(parts: &mut Parts, Extent { w, h, x, z, .. }: Extent) {
    let frame = 0.04_f32.min(0.2 * w).min(0.2 * h);
    parts.cuboid([-x, h - frame, -z], [x, h, z], Surface::PictureFrame);
    parts.cuboid([-x, 0.0, -z], [x, frame, z], Surface::PictureFrame);
    parts.cuboid(
        [-x, frame, -z],
        [-x + frame, h - frame, z],
        Surface::PictureFrame,
    );
    parts.cuboid(
        [x - frame, frame, -z],
        [x, h - frame, z],
        Surface::PictureFrame,
    );
    parts.cuboid(
        [-x + frame, frame, -z],
        [x - frame, h - frame, z - 0.005],
        Surface::PictureCanvas,
    );
}

fn cabinet(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid(
        [-x + 0.03, 0.0, -z],
        [x - 0.03, 0.08, z - 0.04],
        Surface::CabinetPaint,
    );
    parts.cuboid([-x, 0.08, -z], [x, h, z - 0.02], Surface::CabinetPaint);
    let handle_bottom = (0.55 * h).min(0.95);
    door_handles(parts, x, z, handle_bottom);
}

fn wall_cabinet(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid([-x, 0.0, -z], [x, h, z - 0.02], Surface::CabinetPaint);
    door_handles(parts, x, z, 0.04);
}

fn bookshelf(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    let board = 0.02;
    parts.cuboid([-x, 0.0, -z], [-x + board, h, z], Surface::CabinetPaint);
    parts.cuboid([x - board, 0.0, -z], [x, h, z], Surface::CabinetPaint);
    parts.cuboid(
        [-x + board, 0.0, -z],
        [x - board, h, -z + board],
        Surface::CabinetPaint,
    );
    let shelves = ((h - 0.05) / 0.35).floor().max(1.0) as usize;
    for shelf in 0..=shelves {
        let y = (shelf as f32 * (h - board) / shelves as f32).min(h - board);
        parts.cuboid(
            [-x + board, y, -z + board],
            [x - board, y + board, z],
            Surface::CabinetPaint,
        );
    }
}

fn cushion(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.ellipsoid([-x, 0.0, -z], [x, h, z], Surface::CushionFabric);
}

fn bench(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid([-x, h - 0.06, -z], [x, h, z], Surface::SeatingLeather);
    parts.cuboid(
        [-x, 0.0, -z + 0.02],
        [-x + 0.04, h - 0.06, z - 0.02],
        Surface::Chrome,
    );
    parts.cuboid(
        [x - 0.04, 0.0, -z + 0.02],
        [x, h - 0.06, z - 0.02],
        Surface::Chrome,
    );
    parts.cuboid(
        [-x + 0.04, 0.12, -z + 0.04],
        [x - 0.04, 0.15, z - 0.04],
        Surface::SeatingLeather,
    );
}

fn bed(parts: &mut Parts, Extent { w, h, x, z, .. }: Extent) {
    legs(parts, x, z, 0.06, 0.1, Surface::BedFrame);
    parts.cuboid([-x, 0.0, -z], [x, h, -z + 0.06], Surface::BedFrame);
    parts.cuboid([-x, 0.1, -z + 0.06], [x, 0.32, z], Surface::BedFrame);
    parts.cuboid(
        [-x + 0.03, 0.32, -z + 0.08],
        [x - 0.03, 0.55, z - 0.02],
        Surface::BedLinen,
    );
    parts.cuboid(
        [-x + 0.01, 0.45, -z + PILLOW_DEPTH + 0.01],
        [x - 0.01, DUVET_TOP, z],
        Surface::BedLinen,
    );
    let pillows = if w > 1.3 { 2 } else { 1 };
    let pillow_width = (w - 0.1) / pillows as f32;
    for pillow in 0..pillows {
        let left = -x + 0.05 + pillow as f32 * pillow_width;
        parts.ellipsoid(
            [left + 0.02, 0.55, -z + 0.1],
            [left + pillow_width - 0.02, 0.68, -z + PILLOW_DEPTH],
            Surface::BedLinen,
        );
    }
}

fn chest_of_drawers(parts: &mut Parts, Extent { w, h, x, z, .. }: Extent) {
    parts.cuboid(
        [-x + 0.03, 0.0, -z],
        [x - 0.03, 0.06, z - 0.04],
        Surface::ChestWood,
    );
    parts.cuboid([-x, 0.06, -z], [x, h, z - 0.02], Surface::ChestWood);
    let drawers = ((h - 0.06) / 0.22).round().max(2.0) as usize;
    let drawer_height = (h - 0.06) / drawers as f32;
    for drawer in 0..drawers {
        let bottom = 0.06 + drawer as f32 * drawer_height;
        let middle = bottom + 0.5 * drawer_height;
        parts.cuboid(
            [-x + 0.03, bottom + 0.015, z - 0.02],
            [x - 0.03, bottom + drawer_height - 0.015, z - 0.005],
            Surface::ChestWood,
        );
        for side in [-1.0, 1.0] {
            let knob = side * 0.25 * w;
            parts.cylinder(
                [knob - 0.02, middle - 0.02, z - 0.005],
                [knob + 0.02, middle + 0.02, z],
                Axis::Z,
                Surface::Chrome,
            );
        }
    }
}

fn plant(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    let pot_radius = 0.7 * x.min(z);
    let pot_height = (0.3 * h).min(0.35);
    parts.frustum(
        [-pot_radius, 0.0, -pot_radius],
        [pot_radius, pot_height, pot_radius],
        [0.75, 1.0],
        Surface::PlantPot,
    );
    let foliage_bottom = pot_height + 0.15 * (h - pot_height);
    parts.cylinder(
        [-0.02, pot_height, -0.02],
        [0.02, foliage_bottom + 0.05, 0.02],
        Axis::Y,
        Surface::PlantFoliage,
    );
    if h < 1.0 {
        parts.ellipsoid([-x, foliage_bottom, -z], [x, h, z], Surface::PlantFoliage);
    } else {
        parts.frustum(
            [-x, foliage_bottom, -z],
            [x, h, z],
            [1.0, 0.0],
            Surface::PlantFoliage,
        );
    }
}

fn vanity_sink(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    let rim = h - 0.15;
    parts.cuboid(
        [-x + 0.03, 0.0, -z],
        [x - 0.03, 0.08, z - 0.05],
        Surface::SinkPorcelain,
    );
    parts.cuboid(
        [-x, 0.08, -z],
        [x, rim - 0.15, z - 0.02],
        Surface::SinkPorcelain,
    );
    hollow_box(
        parts,
        [-x, rim - 0.15, -z],
        [x, rim, z],
        0.1,
        0.02,
        Surface::SinkPorcelain,
    );
    faucet(parts, rim, h, -z + 0.03);
}

fn kitchen_sink(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    let rim = h - 0.25;
    parts.cuboid([-x, 0.0, -z], [x, 0.1, z - 0.06], Surface::CounterFront);
    parts.cuboid(
        [-x, 0.1, -z],
        [x, rim - 0.2, z - 0.03],
        Surface::CounterFront,
    );
    hollow_box(
        parts,
        [-x, rim - 0.2, -z],
        [x, rim, z],
        0.1,
        0.02,
        Surface::StainlessSteel,
    );
    faucet(parts, rim, h, -z + 0.03);
}

fn utility_sink(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    let rim = h - 0.2;
    let basin_bottom = rim - 0.35;
    legs(
        parts,
        x - 0.02,
        z - 0.02,
        0.04,
        basin_bottom,
        Surface::Chrome,
    );
    hollow_box(
        parts,
        [-x, basin_bottom, -z],
        [x, rim, z],
        0.06,
        0.04,
        Surface::SinkPorcelain,
    );
    faucet(parts, rim, h, -z + 0.01);
}

fn toilet(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    let bowl_back = -z + 0.12;
    parts.cuboid(
        [-x + 0.02, 0.42, -z],
        [x - 0.02, h - 0.03, -z + 0.2],
        Surface::ToiletPorcelain,
    );
    parts.cuboid(
        [-x, h - 0.03, -z],
        [x, h, -z + 0.21],
        Surface::ToiletPorcelain,
    );
    parts.frustum(
        [-0.13, 0.0, bowl_back + 0.05],
        [0.13, 0.3, z - 0.12],
        [0.8, 1.0],
        Surface::ToiletPorcelain,
    );
    parts.frustum(
        [-x, 0.3, bowl_back],
        [x, 0.4, z],
        [0.8, 1.0],
        Surface::ToiletPorcelain,
    );
    parts.cylinder(
        [-x, 0.4, bowl_back],
        [x, 0.43, z],
        Axis::Y,
        Surface::ToiletPorcelain,
    );
}

fn stool(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cylinder([-x, h - 0.05, -z], [x, h, z], Axis::Y, Surface::StoolSeat);
    let (leg_x, leg_z) = (0.55 * x, 0.55 * z);
    legs(
        parts,
        leg_x + 0.015,
        leg_z + 0.015,
        0.03,
        h - 0.05,
        Surface::Chrome,
    );
    let ring = 0.25 * h;
    parts.cuboid(
        [-leg_x, ring, -leg_z - 0.01],
        [leg_x, ring + 0.02, -leg_z + 0.01],
        Surface::Chrome,
    );
    parts.cuboid(
        [-leg_x, ring, leg_z - 0.01],
        [leg_x, ring + 0.02, leg_z + 0.01],
        Surface::Chrome,
    );
}

fn towel(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    for side in [-1.0, 1.0] {
        let bracket = side * (x - 0.03);
        parts.cuboid(
            [bracket - 0.01, h - 0.04, -z],
            [bracket + 0.01, h - 0.01, -z + 0.05],
            Surface::Chrome,
        );
    }
    parts.cylinder(
        [-x, h - 0.035, -z + 0.04],
        [x, h - 0.005, -z + 0.07],
        Axis::X,
        Surface::Chrome,
    );
    parts.cuboid(
        [-x + 0.05, 0.0, -z + 0.03],
        [x - 0.05, h - 0.035, z],
        Surface::TowelTerry,
    );
}

fn television(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid([-0.4 * x, 0.0, -z], [0.4 * x, 0.02, z], Surface::ScreenCase);
    parts.cuboid(
        [-0.03, 0.02, -0.03],
        [0.03, 0.12, 0.03],
        Surface::ScreenCase,
    );
    parts.cuboid([-x, 0.1, -0.03], [x, h, 0.02], Surface::ScreenCase);
    parts.cuboid(
        [-x + 0.02, 0.12, 0.02],
        [x - 0.02, h - 0.02, 0.03],
        Surface::ScreenGlass,
    );
}

fn wall_television(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid([-x, 0.0, -z], [x, h, z - 0.005], Surface::ScreenCase);
    parts.cuboid(
        [-x + 0.02, 0.02, z - 0.005],
        [x - 0.02, h - 0.02, z],
        Surface::ScreenGlass,
    );
}

fn shower(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid([-x, 0.0, -z], [x, 0.08, z], Surface::ShowerTray);
    let glass_top = h - 0.1;
    parts.cuboid(
        [-x, 0.08, z - 0.01],
        [x, glass_top, z],
        Surface::ShowerGlass,
    );
    parts.cuboid(
        [-x, 0.08, -z],
        [-x + 0.01, glass_top, z - 0.01],
        Surface::ShowerGlass,
    );
    parts.cuboid(
        [x - 0.01, 0.08, -z],
        [x, glass_top, z - 0.01],
        Surface::ShowerGlass,
    );
    parts.cylinder(
        [-0.015, 0.9, -z + 0.02],
        [0.015, h, -z + 0.05],
        Axis::Y,
        Surface::Chrome,
    );
    parts.cuboid(
        [-0.01, h - 0.22, -z + 0.05],
        [0.01, h - 0.2, -z + 0.15],
        Surface::Chrome,
    );
    parts.cylinder(
        [-0.1, h - 0.25, -z + 0.05],
        [0.1, h - 0.22, -z + 0.25],
        Axis::Y,
        Surface::Chrome,
    );
}

fn bathtub(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    let rim = h - 0.1;
    hollow_box(
        parts,
        [-x, 0.0, -z],
        [x, rim, z],
        0.08,
        0.12,
        Surface::BathtubEnamel,
    );
    let tap = -x + 0.04;
    parts.cylinder(
        [tap - 0.02, rim, -0.02],
        [tap + 0.02, h, 0.02],
        Axis::Y,
        Surface::Chrome,
    );
    parts.cuboid(
        [tap, h - 0.03, -0.015],
        [tap + 0.12, h, 0.015],
        Surface::Chrome,
    );
}

fn counter(parts: &mut Parts, Extent { w, h, x, z, .. }: Extent) {
    parts.cuboid([-x, 0.0, -z], [x, 0.1, z - 0.06], Surface::CounterFront);
    parts.cuboid(
        [-x, 0.1, -z],
        [x, h - 0.04, z - 0.03],
        Surface::CounterFront,
    );
    parts.cuboid([-x, h - 0.04, -z], [x, h, z], Surface::CounterStone);
    let handles = (w / 0.5).round().max(1.0) as usize;
    for handle in 0..handles {
        let center = -x + (handle as f32 + 0.5) * w / handles as f32;
        parts.cuboid(
            [center - 0.08, h - 0.15, z - 0.03],
            [center + 0.08, h - 0.13, z - 0.01],
            Surface::Chrome,
        );
    }
}

fn fireplace(parts: &mut Parts, Extent { w, h, x, z, .. }: Extent) {
    let pillar = 0.2 * w;
    let opening_top = 0.62 * h;
    parts.cuboid([-x, 0.0, -z], [x, 0.08, z], Surface::FireplaceBrick);
    parts.cuboid(
        [-x + 0.05, 0.08, -z],
        [-x + 0.05 + pillar, h - 0.08, z - 0.1],
        Surface::FireplaceBrick,
    );
    parts.cuboid(
        [x - 0.05 - pillar, 0.08, -z],
        [x - 0.05, h - 0.08, z - 0.1],
        Surface::FireplaceBrick,
    );
    parts.cuboid(
        [-x + 0.05 + pillar, opening_top, -z],
        [x - 0.05 - pillar, h - 0.08, z - 0.1],
        Surface::FireplaceBrick,
    );
    parts.cuboid(
        [-x + 0.05 + pillar, 0.08, -z],
        [x - 0.05 - pillar, opening_top, -z + 0.08],
        Surface::FireplaceSoot,
    );
    for log in 0..2 {
        let back = -0.05 + log as f32 * 0.13;
        parts.cylinder(
            [-0.25 * w, 0.08, back],
            [0.25 * w, 0.2, back + 0.12],
            Axis::X,
            Surface::FireplaceSoot,
        );
    }
    parts.cuboid(
        [-x, h - 0.08, -z],
        [x, h, z - 0.05],
        Surface::FireplaceBrick,
    );
}

fn treadmill(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid(
        [-x, 0.0, -z + 0.1],
        [x - 0.1, 0.05, z - 0.1],
        Surface::Chrome,
    );
    parts.cuboid(
        [-x, 0.05, -z + 0.1],
        [x - 0.1, 0.2, z - 0.1],
        Surface::GymRubber,
    );
    for side in [-1.0, 1.0] {
        let post = side * (z - 0.03);
        parts.cuboid(
            [x - 0.1, 0.0, post - 0.03],
            [x - 0.04, h - 0.1, post + 0.03],
            Surface::Chrome,
        );
        parts.cylinder(
            [x - 0.6, h - 0.3, post - 0.02],
            [x - 0.1, h - 0.26, post + 0.02],
            Axis::X,
            Surface::Chrome,
        );
    }
    parts.cuboid([x - 0.3, h - 0.12, -z], [x, h, z], Surface::GymRubber);
}

fn exercise_bike(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    parts.cuboid([-x, 0.0, -z], [-x + 0.08, 0.06, z], Surface::Chrome);
    parts.cuboid([x - 0.08, 0.0, -z], [x, 0.06, z], Surface::Chrome);
    parts.cuboid([-x, 0.06, -0.04], [x, 0.12, 0.04], Surface::Chrome);
    parts.cylinder(
        [x - 0.45, 0.12, -0.05],
        [x - 0.05, 0.52, 0.05],
        Axis::Z,
        Surface::GymRubber,
    );
    parts.cuboid(
        [-x + 0.25, 0.12, -0.03],
        [-x + 0.31, h - 0.3, 0.03],
        Surface::Chrome,
    );
    parts.cuboid(
        [-x + 0.15, h - 0.3, -0.12],
        [-x + 0.45, h - 0.24, 0.12],
        Surface::GymRubber,
    );
    parts.cuboid(
        [x - 0.3, 0.52, -0.03],
        [x - 0.24, h - 0.04, 0.03],
        Surface::Chrome,
    );
    parts.cylinder(
        [x - 0.3, h - 0.04, -z],
        [x - 0.24, h, z],
        Axis::Z,
        Surface::Chrome,
    );
}

fn dumbbell_rack(parts: &mut Parts, Extent { w, h, x, z, .. }: Extent) {
    parts.cuboid([-x, 0.0, -z], [-x + 0.05, h, z], Surface::Chrome);
    parts.cuboid([x - 0.05, 0.0, -z], [x, h, z], Surface::Chrome);
    let shelves = [0.06, 0.45 * h];
    for shelf in shelves {
        parts.cuboid(
            [-x + 0.05, shelf, -z],
            [x - 0.05, shelf + 0.04, z],
            Surface::Chrome,
        );
        let rest = shelf + 0.04;
        let count = ((w - 0.1) / 0.25).floor().max(1.0) as usize;
        let spacing = (w - 0.1) / count as f32;
        for dumbbell in 0..count {
            let center = -x + 0.05 + (dumbbell as f32 + 0.5) * spacing;
            parts.cylinder(
                [center - 0.02, rest + 0.05, -z + 0.05],
                [center + 0.02, rest + 0.09, z - 0.05],
                Axis::Z,
                Surface::Chrome,
            );
            for end in [-z + 0.05, z - 0.1] {
                parts.cylinder(
                    [center - 0.07, rest, end],
                    [center + 0.07, rest + 0.14, end + 0.05],
                    Axis::Z,
                    Surface::GymRubber,
                );
            }
        }
    }
    parts.cuboid([-x + 0.05, h - 0.04, -z], [x - 0.05, h, z], Surface::Chrome);
}

fn clothes_rack(parts: &mut Parts, Extent { w, h, x, z, .. }: Extent) {
    for side in [-1.0, 1.0] {
        let post = side * (x - 0.025);
        parts.cuboid(
            [post - 0.025, 0.0, -z],
            [post + 0.025, 0.04, z],
            Surface::Chrome,
        );
        parts.cylinder(
            [post - 0.02, 0.04, -0.02],
            [post + 0.02, h, 0.02],
            Axis::Y,
            Surface::Chrome,
        );
    }
    parts.cylinder(
        [-x + 0.05, h - 0.06, -0.02],
        [x - 0.05, h - 0.02, 0.02],
        Axis::X,
        Surface::Chrome,
    );
    let garments = ((w - 0.2) / 0.12).floor().max(1.0) as usize;
    let spacing = (w - 0.2) / garments as f32;
    for garment in 0..garments {
        let center = -x + 0.1 + (garment as f32 + 0.5) * spacing;
        parts.cuboid(
            [center - 0.025, (h - 0.8).max(0.1), -z + 0.03],
            [center + 0.025, h - 0.08, z - 0.03],
            Surface::ClothesFabric,
        );
    }
}

fn laundry_basket(parts: &mut Parts, Extent { h, x, z, .. }: Extent) {
    hollow_box(
        parts,
        [-x, 0.0, -z],
        [x, 0.8 * h, z],
        0.02,
        0.03,
        Surface::BasketWicker,
    );
    parts.ellipsoid(
        [-x + 0.03, 0.45 * h, -z + 0.03],
        [x - 0.03, h, z - 0.03],
        Surface::ClothesFabric,
    );
}

/// Writes the primitives of one object: a model's frame moved into the world, one label.
struct Parts<'a> {
    mesh: &'a mut MeshBuilder,
    placement: Placement,
    class: SemanticClass,
    instance: InstanceId,
}

impl Parts<'_> {
    fn label(&self, surface: Surface) -> TriangleLabel {
        TriangleLabel {
            class: self.class,
            material: surface.id(),
            instance: Some(self.instance),
        }
    }

    fn cuboid(&mut self, min: [f32; 3], max: [f32; 3], surface: Surface) {
        let label = self.label(surface);
        self.mesh
            .cuboid(&self.placement, bounds(min, max), [label; 6]);
    }

    fn cylinder(&mut self, min: [f32; 3], max: [f32; 3], axis: Axis, surface: Surface) {
        let label = self.label(surface);
        self.mesh
            .cylinder(&self.placement, bounds(min, max), axis, label);
    }

    /// A truncated cone along y with the given end scales, bottom first.
    fn frustum(&mut self, min: [f32; 3], max: [f32; 3], scales: [f32; 2], surface: Surface) {
        let label = self.label(surface);
        self.mesh
            .frustum(&self.placement, bounds(min, max), Axis::Y, scales, label);
    }

    fn ellipsoid(&mut self, min: [f32; 3], max: [f32; 3], surface: Surface) {
        let label = self.label(surface);
        self.mesh
            .ellipsoid(&self.placement, bounds(min, max), label);
    }
}

fn bounds(min: [f32; 3], max: [f32; 3]) -> BoundingBox {
    BoundingBox::new(Vec3::from_array(min), Vec3::from_array(max))
}

/// Four square legs of side `thickness` and height `height` in the corners of the rectangle
/// [−x, x] × [−z, z].
fn legs(parts: &mut Parts, x: f32, z: f32, thickness: f32, height: f32, surface: Surface) {
    for (sign_x, sign_z) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let outer_x = sign_x * x;
        let outer_z = sign_z * z;
        let inner_x = outer_x - sign_x * thickness;
        let inner_z = outer_z - sign_z * thickness;
        parts.cuboid(
            [outer_x.min(inner_x), 0.0, outer_z.min(inner_z)],
            [outer_x.max(inner_x), height, outer_z.max(inner_z)],
            surface,
        );
    }
}

/// An open-topped box: four walls of thickness `wall` and a floor of thickness `floor`.
fn hollow_box(
    parts: &mut Parts,
    min: [f32; 3],
    max: [f32; 3],
    wall: f32,
    floor: f32,
    surface: Surface,
) {
    let [x0, y0, z0] = min;
    let [x1, y1, z1] = max;
    parts.cuboid([x0, y0, z0], [x1, y0 + floor, z1], surface);
    parts.cuboid([x0, y0 + floor, z0], [x1, y1, z0 + wall], surface);
    parts.cuboid([x0, y0 + floor, z1 - wall], [x1, y1, z1], surface);
    parts.cuboid(
        [x0, y0 + floor, z0 + wall],
        [x0 + wall, y1, z1 - wall],
        surface,
    );
    parts.cuboid(
        [x1 - wall, y0 + floor, z0 + wall],
        [x1, y1, z1 - wall],
        surface,
    );
}

/// A tap standing on a basin's back rim at `rim`, its spout reaching `top`, its post's back at
/// `back`.
fn faucet(parts: &mut Parts, rim: f32, top: f32, back: f32) {
    parts.cylinder(
        [-0.02, rim, back],
        [0.02, top, back + 0.04],
        Axis::Y,
        Surface::Chrome,
    );
    parts.cuboid(
        [-0.015, top - 0.03, back + 0.02],
        [0.015, top, back + 0.16],
        Surface::Chrome,
    );
}

/// Door handles on the front of a cabinet of half width `x` and half depth `z`, starting at
/// height `bottom`: one handle for a narrow cabinet, a pair in the middle for a wide one.
fn door_handles(parts: &mut Parts, x: f32, z: f32, bottom: f32) {
    let positions: &[f32] = if x > 0.35 { &[-0.05, 0.05] } else { &[0.6] };
    for &position in positions {
        let center = if x > 0.35 { position } else { position * x };
        parts.cuboid(
            [center - 0.01, bottom, z - 0.02],
            [center + 0.01, bottom + 0.12, z],
            Surface::Chrome,
        );
    }
}

/// A sofa or armchair: legs, a base, seat pads, a back rest and two arm rests.
fn upholstered_seat(parts: &mut Parts, Extent { h, x, z, .. }: Extent, surface: Surface) {
    legs(parts, x - 0.04, z - 0.04, 0.06, 0.1, Surface::Chrome);
    parts.cuboid([-x, 0.1, -z], [x, SEAT_HEIGHT - 0.05, z], surface);
    let seat_left = -x + SEAT_ARM_WIDTH;
    let seat_width = 2.0 * (x - SEAT_ARM_WIDTH);
    let pads = (seat_width / 0.7).round().max(1.0) as usize;
    let pad_width = seat_width / pads as f32;
    for pad in 0..pads {
        let left = seat_left + pad as f32 * pad_width;
        parts.cuboid(
            [left + 0.005, SEAT_HEIGHT - 0.05, -z + SEAT_BACK_DEPTH],
            [left + pad_width - 0.005, SEAT_HEIGHT, z],
            surface,
        );
    }
    parts.cuboid(
        [-x, SEAT_HEIGHT - 0.05, -z],
        [x, h, -z + SEAT_BACK_DEPTH],
        surface,
    );
    for side in [-1.0, 1.0] {
        let (inner, outer) = (side * (x - SEAT_ARM_WIDTH), side * x);
        parts.cuboid(
            [inner.min(outer), SEAT_HEIGHT - 0.05, -z + SEAT_BACK_DEPTH],
            [inner.max(outer), SEAT_HEIGHT + 0.18, z],
            surface,
        );
    }
}
