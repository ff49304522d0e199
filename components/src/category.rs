use serde::{Deserialize, Serialize};

/// The 21 object categories of the Habitat 2020 ObjectNav challenge, in its task-category order:
/// `ObjectCategory::ALL[i].task_category_id() == i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectCategory {
    Chair,
    Table,
    Picture,
    Cabinet,
    Cushion,
    Sofa,
    Bed,
    ChestOfDrawers,
    Plant,
    Sink,
    Toilet,
    Stool,
    Towel,
    TvMonitor,
    Shower,
    Bathtub,
    Counter,
    Fireplace,
    GymEquipment,
    Seating,
    Clothes,
}

impl ObjectCategory {
    /// Every category, indexed by its task category id.
    pub const ALL: [ObjectCategory; 21] = [
        Self::Chair,
        Self::Table,
        Self::Picture,
        Self::Cabinet,
        Self::Cushion,
        Self::Sofa,
        Self::Bed,
        Self::ChestOfDrawers,
        Self::Plant,
        Self::Sink,
        Self::Toilet,
        Self::Stool,
        Self::Towel,
        Self::TvMonitor,
        Self::Shower,
        Self::Bathtub,
        Self::Counter,
        Self::Fireplace,
        Self::GymEquipment,
        Self::Seating,
        Self::Clothes,
    ];

    /// The id Habitat's `category_to_task_category_id` gives this category.
    pub fn task_category_id(self) -> usize {
        self as usize
    }

    /// The Habitat name, e.g. `chest_of_drawers`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Chair => "chair",
            Self::Table => "table",
            Self::Picture => "picture",
            Self::Cabinet => "cabinet",
            Self::Cushion => "cushion",
            Self::Sofa => "sofa",
            Self::Bed => "bed",
            Self::ChestOfDrawers => "chest_of_drawers",
            Self::Plant => "plant",
            Self::Sink => "sink",
            Self::Toilet => "toilet",
            Self::Stool => "stool",
            Self::Towel => "towel",
            Self::TvMonitor => "tv_monitor",
            Self::Shower => "shower",
            Self::Bathtub => "bathtub",
            Self::Counter => "counter",
            Self::Fireplace => "fireplace",
            Self::GymEquipment => "gym_equipment",
            Self::Seating => "seating",
            Self::Clothes => "clothes",
        }
    }

    /// The category with this Habitat name, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|category| category.name() == name)
    }

    /// How the category reads in an English sentence, e.g. "chest of drawers".
    pub fn phrase(self) -> &'static str {
        match self {
            Self::ChestOfDrawers => "chest of drawers",
            Self::TvMonitor => "tv",
            Self::GymEquipment => "exercise machine",
            other => other.name(),
        }
    }
}

/// The kinds of room a procedural house is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomType {
    Bedroom,
    Bathroom,
    Kitchen,
    LivingRoom,
    DiningRoom,
    Hallway,
    Office,
    LaundryRoom,
}

impl RoomType {
    pub const ALL: [RoomType; 8] = [
        Self::Bedroom,
        Self::Bathroom,
        Self::Kitchen,
        Self::LivingRoom,
        Self::DiningRoom,
        Self::Hallway,
        Self::Office,
        Self::LaundryRoom,
    ];

    /// The snake_case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Bedroom => "bedroom",
            Self::Bathroom => "bathroom",
            Self::Kitchen => "kitchen",
            Self::LivingRoom => "living_room",
            Self::DiningRoom => "dining_room",
            Self::Hallway => "hallway",
            Self::Office => "office",
            Self::LaundryRoom => "laundry_room",
        }
    }

    /// The room type with this snake_case name, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|room| room.name() == name)
    }

    /// How the room reads in an English sentence, e.g. "living room".
    pub fn phrase(self) -> &'static str {
        match self {
            Self::LivingRoom => "living room",
            Self::DiningRoom => "dining room",
            Self::LaundryRoom => "laundry room",
            other => other.name(),
        }
    }
}
