use vxn_components::{Material, MaterialId, Pattern, RoomType};

/// Every surface material of a procedural house. `Surface::ALL[i]` is material `i` of the scene's
/// palette, so `surface as MaterialId` is its index in [`vxn_components::Scene::materials`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Surface {
    BathroomTile,
    KitchenTile,
    LaundryTile,
    LivingRoomCarpet,
    DiningRoomWalnut,
    HallwayPine,
    OfficeBeech,
    BedroomCarpet,
    WhitePaint,
    CreamPaint,
    SagePaint,
    BluePaint,
    PeachPaint,
    YellowPaint,
    LavenderPaint,
    GreyPaint,
    ExteriorRender,
    GypsumCeiling,
    AcousticCeiling,
    ChairWood,
    TableWood,
    PictureFrame,
    PictureCanvas,
    CabinetPaint,
    CushionFabric,
    SofaUpholstery,
    BedFrame,
    BedLinen,
    ChestWood,
    PlantFoliage,
    PlantPot,
    SinkPorcelain,
    ToiletPorcelain,
    StoolSeat,
    TowelTerry,
    ScreenGlass,
    ScreenCase,
    ShowerGlass,
    ShowerTray,
    BathtubEnamel,
    CounterStone,
    CounterFront,
    FireplaceBrick,
    FireplaceSoot,
    GymRubber,
    SeatingLeather,
    ClothesFabric,
    BasketWicker,
    Chrome,
    StainlessSteel,
    AreaRug,
    BathRug,
    Curtain,
}

// Random-incidence absorption coefficients per octave band, 125–4000 Hz, of the surfaces of
// furnished homes. Unless a table says otherwise, its row is from the classic table "Sound
// absorption coefficients of general building materials and furnishings" of F. Alton Everest
// and Ken C. Pohlmann, "Master Handbook of Acoustics" (McGraw-Hill, 5th ed. 2009), as reproduced
// by sengpielaudio (https://sengpielaudio.com/calculator-RT60Coeff.htm) and by Calculla
// (https://calculla.com/sound_alpha_coefficients).

/// Painted 12 mm plasterboard on studs (the walls and ceilings of timber-frame houses, whose
/// panels also absorb the lowest octaves by flexing): Calculla's row "Plasterboard (12 mm
/// paneling on studs)".
const PLASTERBOARD_ON_STUDS: [f32; 6] = [0.29, 0.10, 0.06, 0.05, 0.04, 0.04];
/// Painted concrete block (the exterior render): the row "Concrete block, painted".
const PAINTED_BLOCK: [f32; 6] = [0.10, 0.05, 0.06, 0.07, 0.09, 0.08];
/// A wood floor on joists: the row "Wood" (floors) / "wood on joists".
const WOOD_FLOOR_ON_JOISTS: [f32; 6] = [0.15, 0.11, 0.10, 0.07, 0.06, 0.07];
/// Solid wood furniture, doors and frames: Calculla's row "Doors (solid wood panels)".
const SOLID_WOOD_PANEL: [f32; 6] = [0.10, 0.07, 0.05, 0.04, 0.04, 0.04];
/// A heavy carpet on a foam or hair-felt underlay, wall to wall: the row "Carpet, heavy, on
/// 40-oz hairfelt or foam rubber".
const CARPET_ON_UNDERLAY: [f32; 6] = [0.08, 0.24, 0.57, 0.69, 0.71, 0.73];
/// A heavy carpet laid straight on a hard floor, with no underlay (a bath rug): the row
/// "Carpet, heavy, on concrete".
const CARPET_ON_CONCRETE: [f32; 6] = [0.02, 0.06, 0.14, 0.37, 0.60, 0.65];
/// Glazed ceramic tile, porcelain, enamel, stone and bare metal (hard, non-porous surfaces):
/// the row "Marble or glazed tile".
const GLAZED_TILE: [f32; 6] = [0.01, 0.01, 0.01, 0.01, 0.02, 0.02];
/// Hard plastic, laminate and rubber: the row "Linoleum, asphalt, rubber, or cork tile on
/// concrete".
const LINOLEUM_OR_RUBBER: [f32; 6] = [0.02, 0.03, 0.03, 0.03, 0.03, 0.02];
/// Upholstered seating and beds (fabric or leather over foam; a mattress under its duvet):
/// the row "Seats, fabric-upholstered, empty".
const UPHOLSTERED_SEATING: [f32; 6] = [0.49, 0.66, 0.80, 0.88, 0.82, 0.70];
/// Heavy draped cloth (curtains, towels, hanging clothes): the row "Medium velour, 14 oz/yd²,
/// draped to half area", the table's row for curtains hung in folds.
const DRAPED_FABRIC: [f32; 6] = [0.07, 0.31, 0.49, 0.75, 0.70, 0.60];
/// Thin fabric flat against a surface (a painting's canvas): the row "Light velour, 10 oz/yd²,
/// hung straight, in contact with wall".
const FABRIC_FLAT_ON_WALL: [f32; 6] = [0.03, 0.04, 0.11, 0.17, 0.24, 0.35];
/// Small panes of glass (screens, shower screens): Calculla's row "Glass (small pane)".
const SMALL_GLASS_PANE: [f32; 6] = [0.04, 0.04, 0.03, 0.03, 0.02, 0.02];
/// Unglazed brick (the fireplace): the row "Brick, unglazed".
const UNGLAZED_BRICK: [f32; 6] = [0.03, 0.03, 0.03, 0.04, 0.05, 0.07];
/// Suspended acoustic ceiling board: the row "Ceiling board, fiberglass cloth faced, 1-in
/// nubby surface" of R. F. Barron, "Industrial Noise Control and Acoustics" (Marcel Dekker
/// 2003), Appendix D.
const ACOUSTIC_CEILING_BOARD: [f32; 6] = [0.06, 0.25, 0.68, 0.97, 0.99, 0.92];
/// Wooden benches and seats, empty (open-weave wicker, foliage and other open, light
/// structures that let sound in but hold little porous material): the row "empty metal/wood
/// seats" of sengpielaudio's table.
const OPEN_WOOD_STRUCTURE: [f32; 6] = [0.15, 0.19, 0.22, 0.39, 0.38, 0.30];

impl Surface {
    /// Every surface, in palette order.
    pub const ALL: [Surface; 53] = [
        Self::BathroomTile,
        Self::KitchenTile,
        Self::LaundryTile,
        Self::LivingRoomCarpet,
        Self::DiningRoomWalnut,
        Self::HallwayPine,
        Self::OfficeBeech,
        Self::BedroomCarpet,
        Self::WhitePaint,
        Self::CreamPaint,
        Self::SagePaint,
        Self::BluePaint,
        Self::PeachPaint,
        Self::YellowPaint,
        Self::LavenderPaint,
        Self::GreyPaint,
        Self::ExteriorRender,
        Self::GypsumCeiling,
        Self::AcousticCeiling,
        Self::ChairWood,
        Self::TableWood,
        Self::PictureFrame,
        Self::PictureCanvas,
        Self::CabinetPaint,
        Self::CushionFabric,
        Self::SofaUpholstery,
        Self::BedFrame,
        Self::BedLinen,
        Self::ChestWood,
        Self::PlantFoliage,
        Self::PlantPot,
        Self::SinkPorcelain,
        Self::ToiletPorcelain,
        Self::StoolSeat,
        Self::TowelTerry,
        Self::ScreenGlass,
        Self::ScreenCase,
        Self::ShowerGlass,
        Self::ShowerTray,
        Self::BathtubEnamel,
        Self::CounterStone,
        Self::CounterFront,
        Self::FireplaceBrick,
        Self::FireplaceSoot,
        Self::GymRubber,
        Self::SeatingLeather,
        Self::ClothesFabric,
        Self::BasketWicker,
        Self::Chrome,
        Self::StainlessSteel,
        Self::AreaRug,
        Self::BathRug,
        Self::Curtain,
    ];

    /// The wall paints rooms choose from.
    pub const WALL_PAINTS: [Surface; 8] = [
        Self::WhitePaint,
        Self::CreamPaint,
        Self::SagePaint,
        Self::BluePaint,
        Self::PeachPaint,
        Self::YellowPaint,
        Self::LavenderPaint,
        Self::GreyPaint,
    ];

    /// The index of this surface in the scene's palette.
    pub fn id(self) -> MaterialId {
        self as MaterialId
    }

    /// The floor of a room type: tile in wet rooms, wood in the dining room, hallway and office,
    /// wall-to-wall carpet on an underlay in the living room and bedrooms (the soft floor that,
    /// with the upholstered furniture, brings their reverberation to that of furnished homes),
    /// each with its own colour and pattern.
    pub fn floor_of(room_type: RoomType) -> Surface {
        match room_type {
            RoomType::Bathroom => Self::BathroomTile,
            RoomType::Kitchen => Self::KitchenTile,
            RoomType::LaundryRoom => Self::LaundryTile,
            RoomType::LivingRoom => Self::LivingRoomCarpet,
            RoomType::DiningRoom => Self::DiningRoomWalnut,
            RoomType::Hallway => Self::HallwayPine,
            RoomType::Office => Self::OfficeBeech,
            RoomType::Bedroom => Self::BedroomCarpet,
        }
    }

    /// The ceiling of a room type: acoustic tile in the office, gypsum board elsewhere.
    pub fn ceiling_of(room_type: RoomType) -> Surface {
        match room_type {
            RoomType::Office => Self::AcousticCeiling,
            _ => Self::GypsumCeiling,
        }
    }

    /// The rug laid in the middle of a room type's hard floor, if any: an area rug on a pad in
    /// the dining room, kitchen and hallway (a runner there), a bath rug in the wet rooms.
    /// Living rooms and bedrooms are carpeted wall to wall, and the office's acoustic ceiling
    /// already damps it as much as a rug would.
    pub fn rug_of(room_type: RoomType) -> Option<Surface> {
        match room_type {
            RoomType::DiningRoom | RoomType::Kitchen | RoomType::Hallway => Some(Self::AreaRug),
            RoomType::Bathroom | RoomType::LaundryRoom => Some(Self::BathRug),
            RoomType::LivingRoom | RoomType::Bedroom | RoomType::Office => None,
        }
    }

    /// The material: name, linear albedo, pattern, octave-band absorption and scattering.
    pub fn material(self) -> Material {
        let solid = Pattern::Solid;
        let stripes = |period, contrast| Pattern::Stripes { period, contrast };
        let checker = |period, contrast| Pattern::Checker { period, contrast };
        let (name, albedo, pattern, absorption, scattering) = match self {
            Self::BathroomTile => (
                "bathroom_tile",
                [0.55, 0.70, 0.80],
                checker(0.15, 0.35),
                GLAZED_TILE,
                0.05,
            ),
            Self::KitchenTile => (
                "kitchen_tile",
                [0.72, 0.62, 0.45],
                checker(0.3, 0.3),
                GLAZED_TILE,
                0.05,
            ),
            Self::LaundryTile => (
                "laundry_tile",
                [0.45, 0.47, 0.50],
                checker(0.25, 0.4),
                GLAZED_TILE,
                0.05,
            ),
            Self::LivingRoomCarpet => (
                "living_room_carpet",
                [0.42, 0.36, 0.30],
                solid,
                CARPET_ON_UNDERLAY,
                0.2,
            ),
            Self::DiningRoomWalnut => (
                "dining_room_walnut_floor",
                [0.30, 0.18, 0.10],
                stripes(0.12, 0.3),
                WOOD_FLOOR_ON_JOISTS,
                0.1,
            ),
            Self::HallwayPine => (
                "hallway_pine_floor",
                [0.70, 0.52, 0.30],
                stripes(0.18, 0.2),
                WOOD_FLOOR_ON_JOISTS,
                0.1,
            ),
            Self::OfficeBeech => (
                "office_beech_floor",
                [0.62, 0.42, 0.28],
                stripes(0.09, 0.2),
                WOOD_FLOOR_ON_JOISTS,
                0.1,
            ),
            Self::BedroomCarpet => (
                "bedroom_carpet",
                [0.55, 0.45, 0.42],
                solid,
                CARPET_ON_UNDERLAY,
                0.2,
            ),
            Self::WhitePaint => (
                "white_paint",
                [0.80, 0.80, 0.78],
                solid,
                PLASTERBOARD_ON_STUDS,
                0.05,
            ),
            Self::CreamPaint => (
                "cream_paint",
                [0.80, 0.72, 0.55],
                solid,
                PLASTERBOARD_ON_STUDS,
                0.05,
            ),
            Self::SagePaint => (
                "sage_paint",
                [0.50, 0.60, 0.45],
                solid,
                PLASTERBOARD_ON_STUDS,
                0.05,
            ),
            Self::BluePaint => (
                "blue_paint",
                [0.45, 0.55, 0.72],
                solid,
                PLASTERBOARD_ON_STUDS,
                0.05,
            ),
            Self::PeachPaint => (
                "peach_paint",
                [0.85, 0.58, 0.45],
                solid,
                PLASTERBOARD_ON_STUDS,
                0.05,
            ),
            Self::YellowPaint => (
                "yellow_paint",
                [0.85, 0.78, 0.38],
                solid,
                PLASTERBOARD_ON_STUDS,
                0.05,
            ),
            Self::LavenderPaint => (
                "lavender_paint",
                [0.62, 0.55, 0.75],
                solid,
                PLASTERBOARD_ON_STUDS,
                0.05,
            ),
            Self::GreyPaint => (
                "grey_paint",
                [0.55, 0.55, 0.56],
                solid,
                PLASTERBOARD_ON_STUDS,
                0.05,
            ),
            Self::ExteriorRender => (
                "exterior_render",
                [0.60, 0.57, 0.52],
                solid,
                PAINTED_BLOCK,
                0.3,
            ),
            Self::GypsumCeiling => (
                "gypsum_ceiling",
                [0.85, 0.85, 0.85],
                solid,
                PLASTERBOARD_ON_STUDS,
                0.1,
            ),
            Self::AcousticCeiling => (
                "acoustic_ceiling_tile",
                [0.82, 0.82, 0.80],
                checker(0.6, 0.1),
                ACOUSTIC_CEILING_BOARD,
                0.4,
            ),
            Self::ChairWood => (
                "chair_wood",
                [0.45, 0.22, 0.08],
                solid,
                SOLID_WOOD_PANEL,
                0.3,
            ),
            Self::TableWood => (
                "table_wood",
                [0.35, 0.20, 0.10],
                stripes(0.05, 0.3),
                SOLID_WOOD_PANEL,
                0.3,
            ),
            Self::PictureFrame => (
                "picture_frame",
                [0.05, 0.05, 0.05],
                solid,
                SOLID_WOOD_PANEL,
                0.2,
            ),
            Self::PictureCanvas => (
                "picture_canvas",
                [0.75, 0.25, 0.20],
                checker(0.1, 0.6),
                FABRIC_FLAT_ON_WALL,
                0.2,
            ),
            Self::CabinetPaint => (
                "cabinet_paint",
                [0.12, 0.38, 0.40],
                solid,
                SOLID_WOOD_PANEL,
                0.3,
            ),
            Self::CushionFabric => (
                "cushion_fabric",
                [0.85, 0.55, 0.08],
                checker(0.08, 0.4),
                UPHOLSTERED_SEATING,
                0.6,
            ),
            Self::SofaUpholstery => (
                "sofa_upholstery",
                [0.10, 0.15, 0.40],
                solid,
                UPHOLSTERED_SEATING,
                0.6,
            ),
            Self::BedFrame => (
                "bed_frame",
                [0.25, 0.15, 0.08],
                solid,
                SOLID_WOOD_PANEL,
                0.3,
            ),
            Self::BedLinen => (
                "bed_linen",
                [0.85, 0.85, 0.90],
                stripes(0.2, 0.25),
                UPHOLSTERED_SEATING,
                0.6,
            ),
            Self::ChestWood => (
                "chest_of_drawers_wood",
                [0.40, 0.10, 0.08],
                stripes(0.2, 0.15),
                SOLID_WOOD_PANEL,
                0.3,
            ),
            Self::PlantFoliage => (
                "plant_foliage",
                [0.10, 0.45, 0.10],
                checker(0.05, 0.3),
                OPEN_WOOD_STRUCTURE,
                0.8,
            ),
            Self::PlantPot => ("plant_pot", [0.60, 0.28, 0.15], solid, GLAZED_TILE, 0.1),
            Self::SinkPorcelain => (
                "sink_porcelain",
                [0.88, 0.92, 0.95],
                solid,
                GLAZED_TILE,
                0.05,
            ),
            Self::ToiletPorcelain => (
                "toilet_porcelain",
                [0.95, 0.95, 0.92],
                solid,
                GLAZED_TILE,
                0.05,
            ),
            Self::StoolSeat => (
                "stool_seat",
                [0.70, 0.10, 0.10],
                solid,
                LINOLEUM_OR_RUBBER,
                0.2,
            ),
            Self::TowelTerry => (
                "towel_terry",
                [0.90, 0.45, 0.60],
                stripes(0.06, 0.35),
                DRAPED_FABRIC,
                0.7,
            ),
            Self::ScreenGlass => (
                "screen_glass",
                [0.02, 0.02, 0.03],
                solid,
                SMALL_GLASS_PANE,
                0.02,
            ),
            Self::ScreenCase => (
                "screen_case",
                [0.15, 0.15, 0.16],
                solid,
                LINOLEUM_OR_RUBBER,
                0.1,
            ),
            Self::ShowerGlass => (
                "shower_glass",
                [0.70, 0.85, 0.85],
                solid,
                SMALL_GLASS_PANE,
                0.02,
            ),
            Self::ShowerTray => (
                "shower_tray",
                [0.75, 0.78, 0.80],
                checker(0.05, 0.2),
                GLAZED_TILE,
                0.05,
            ),
            Self::BathtubEnamel => (
                "bathtub_enamel",
                [0.92, 0.88, 0.75],
                solid,
                GLAZED_TILE,
                0.05,
            ),
            Self::CounterStone => (
                "counter_granite",
                [0.30, 0.30, 0.32],
                checker(0.02, 0.5),
                GLAZED_TILE,
                0.05,
            ),
            Self::CounterFront => (
                "counter_front",
                [0.80, 0.76, 0.65],
                stripes(0.6, 0.2),
                LINOLEUM_OR_RUBBER,
                0.1,
            ),
            Self::FireplaceBrick => (
                "fireplace_brick",
                [0.50, 0.18, 0.12],
                stripes(0.075, 0.35),
                UNGLAZED_BRICK,
                0.4,
            ),
            Self::FireplaceSoot => (
                "fireplace_soot",
                [0.03, 0.03, 0.03],
                solid,
                UNGLAZED_BRICK,
                0.4,
            ),
            Self::GymRubber => (
                "gym_rubber",
                [0.08, 0.08, 0.08],
                stripes(0.04, 0.3),
                LINOLEUM_OR_RUBBER,
                0.3,
            ),
            Self::SeatingLeather => (
                "seating_leather",
                [0.35, 0.45, 0.15],
                solid,
                UPHOLSTERED_SEATING,
                0.4,
            ),
            Self::ClothesFabric => (
                "clothes_fabric",
                [0.45, 0.15, 0.50],
                stripes(0.05, 0.4),
                DRAPED_FABRIC,
                0.7,
            ),
            Self::BasketWicker => (
                "basket_wicker",
                [0.65, 0.50, 0.30],
                checker(0.03, 0.3),
                OPEN_WOOD_STRUCTURE,
                0.6,
            ),
            Self::Chrome => ("chrome", [0.75, 0.75, 0.78], solid, GLAZED_TILE, 0.05),
            Self::StainlessSteel => (
                "stainless_steel",
                [0.55, 0.56, 0.58],
                stripes(0.01, 0.1),
                GLAZED_TILE,
                0.05,
            ),
            Self::AreaRug => (
                "area_rug",
                [0.45, 0.14, 0.12],
                stripes(0.3, 0.35),
                CARPET_ON_UNDERLAY,
                0.2,
            ),
            Self::BathRug => (
                "bath_rug",
                [0.80, 0.80, 0.74],
                stripes(0.08, 0.15),
                CARPET_ON_CONCRETE,
                0.2,
            ),
            Self::Curtain => (
                "curtain_velour",
                [0.40, 0.42, 0.58],
                stripes(0.12, 0.3),
                DRAPED_FABRIC,
                0.7,
            ),
        };
        Material {
            name: name.to_owned(),
            albedo,
            pattern,
            absorption,
            scattering,
        }
    }

    /// The palette every procedural house uses, indexed by [`Surface::id`].
    pub fn palette() -> Vec<Material> {
        Self::ALL.iter().map(|surface| surface.material()).collect()
    }
}

/// Words in a material's name, each with the octave-band absorption and the scattering of what
/// it names, in the order they are looked for: soft furnishings before the hard surfaces they
/// may be named with ("sofa_leather", "curtain_glass_door").
const ACOUSTICS_BY_NAME_WORD: [(&[&str], [f32; 6], f32); 11] = [
    (&["carpet", "rug"], CARPET_ON_UNDERLAY, 0.2),
    (
        &[
            "sofa",
            "couch",
            "cushion",
            "upholster",
            "mattress",
            "bed",
            "seat",
        ],
        UPHOLSTERED_SEATING,
        0.6,
    ),
    (
        &["curtain", "drape", "fabric", "cloth", "towel", "textile"],
        DRAPED_FABRIC,
        0.5,
    ),
    (&["acoustic"], ACOUSTIC_CEILING_BOARD, 0.3),
    (&["glass", "window", "mirror"], SMALL_GLASS_PANE, 0.05),
    (
        &[
            "tile",
            "ceramic",
            "marble",
            "porcelain",
            "stone",
            "granite",
            "metal",
            "steel",
            "chrome",
        ],
        GLAZED_TILE,
        0.05,
    ),
    (&["brick"], UNGLAZED_BRICK, 0.2),
    (&["concrete", "cement", "block"], PAINTED_BLOCK, 0.1),
    (
        &["plastic", "laminate", "linoleum", "vinyl", "rubber"],
        LINOLEUM_OR_RUBBER,
        0.05,
    ),
    (
        &["floor", "parquet", "floorboard"],
        WOOD_FLOOR_ON_JOISTS,
        0.1,
    ),
    (
        &["wood", "oak", "pine", "walnut", "timber"],
        SOLID_WOOD_PANEL,
        0.1,
    ),
];

/// The octave-band absorption and the scattering of a material known only by its name (a
/// loaded scene's): those of the first word of [`ACOUSTICS_BY_NAME_WORD`] found in the name,
/// ignoring case, else painted plasterboard on studs, the walls and ceilings of most homes.
pub(crate) fn acoustics_of_material_name(name: &str) -> ([f32; 6], f32) {
    let name = name.to_ascii_lowercase();
    ACOUSTICS_BY_NAME_WORD
        .iter()
        .find(|(words, _, _)| words.iter().any(|word| name.contains(word)))
        .map_or(
            (PLASTERBOARD_ON_STUDS, 0.1),
            |(_, absorption, scattering)| (*absorption, *scattering),
        )
}
