//! The colours of the display, shared by the pictures and the HTML viewer.
//!
//! One table, so that a robot has the same colour in a PNG, an SVG, a GIF and the viewer, and
//! so that tests can check a pixel against the colour it must have. `docs/display.md` lists
//! the same values.

use serde::Serialize;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// The canvas and the free cells of the map.
pub const BACKGROUND: Rgb = [0xFF, 0xFF, 0xFF];
/// The lines between cells (drawn when a cell is at least [`GRID_MIN_SCALE`] pixels wide).
pub const GRID: Rgb = [0xEB, 0xEB, 0xEB];
/// The frame around the map.
pub const BORDER: Rgb = [0x88, 0x88, 0x88];
/// An obstacle that did not change at this step.
pub const OBSTACLE: Rgb = [0x4D, 0x4D, 0x4D];
/// A cell that became an obstacle at this step.
pub const APPEARED: Rgb = [0xA6, 0x61, 0x1A];
/// A cell that stopped being an obstacle at this step.
pub const VANISHED: Rgb = [0xA8, 0xDD, 0xB5];
/// Text.
pub const TEXT: Rgb = [0x1A, 0x1A, 0x1A];
/// A collision found this step and resolved by the avoidance function.
pub const COLLISION_RESOLVED: Rgb = [0x00, 0x00, 0x00];
/// A collision found this step and left unresolved (outside the range ρ, or failed).
pub const COLLISION_OPEN: Rgb = [0xFF, 0x00, 0x00];
/// A robot held back by the motion-control safety check at this step.
pub const SAFETY_WAIT: Rgb = [0xFF, 0x00, 0xFF];
/// A free cell that the chosen robot saw at this step (its field of view).
pub const FIELD_OF_VIEW: Rgb = [0xFF, 0xEE, 0x99];
/// A lifelong task finished at this step: its cell, and a ring around the robot on it.
pub const TASK_DONE: Rgb = [0x00, 0xD2, 0x6A];
/// The outline of a robot.
pub const ROBOT_OUTLINE: Rgb = [0x00, 0x00, 0x00];

/// A cell at least this many pixels wide gets grid lines.
pub const GRID_MIN_SCALE: u32 = 8;
/// A cell at least this many pixels wide shows the robot's index.
pub const LABEL_MIN_SCALE: u32 = 16;

/// The opacity of a planned remaining path.
pub const PLAN_ALPHA: f64 = 0.45;

/// The robots' colours: robot k has `ROBOT_PALETTE[k % ROBOT_PALETTE.len()]`.
///
/// Saturated colours, none of them grey, so that a robot never looks like an obstacle.
pub const ROBOT_PALETTE: [Rgb; 20] = [
    [0x1F, 0x77, 0xB4],
    [0xFF, 0x7F, 0x0E],
    [0x2C, 0xA0, 0x2C],
    [0xD6, 0x27, 0x28],
    [0x94, 0x67, 0xBD],
    [0x8C, 0x56, 0x4B],
    [0xE3, 0x77, 0xC2],
    [0x17, 0xBE, 0xCF],
    [0xBC, 0xBD, 0x22],
    [0x00, 0x5F, 0x73],
    [0xF3, 0xC3, 0x00],
    [0x00, 0x88, 0x56],
    [0x60, 0x4E, 0x97],
    [0xF9, 0x93, 0x79],
    [0x8D, 0xB6, 0x00],
    [0xB3, 0x44, 0x6C],
    [0x88, 0x2D, 0x17],
    [0x56, 0xB4, 0xE9],
    [0x00, 0x00, 0x80],
    [0xCC, 0x79, 0xA7],
];

/// The colour of robot `k`.
pub fn robot_colour(k: usize) -> Rgb {
    ROBOT_PALETTE[k % ROBOT_PALETTE.len()]
}

/// Black or white, whichever reads better on `c` (for a robot's index).
pub fn label_colour(c: Rgb) -> Rgb {
    let [r, g, b] = c.map(f64::from);
    if 0.299 * r + 0.587 * g + 0.114 * b > 150.0 {
        [0, 0, 0]
    } else {
        [0xFF, 0xFF, 0xFF]
    }
}

/// `c` as `#RRGGBB`.
pub fn hex(c: Rgb) -> String {
    format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2])
}

/// The colour table as the viewer reads it (embedded in the HTML file as JSON).
#[derive(Debug, Serialize)]
pub struct ViewerStyle {
    background: String,
    grid: String,
    border: String,
    obstacle: String,
    appeared: String,
    vanished: String,
    text: String,
    collision_resolved: String,
    collision_open: String,
    safety_wait: String,
    robot_outline: String,
    field_of_view: String,
    task_done: String,
    robots: Vec<String>,
    plan_alpha: f64,
    grid_min_scale: u32,
    label_min_scale: u32,
}

impl ViewerStyle {
    /// The one colour table of this module.
    pub fn new() -> Self {
        Self {
            background: hex(BACKGROUND),
            grid: hex(GRID),
            border: hex(BORDER),
            obstacle: hex(OBSTACLE),
            appeared: hex(APPEARED),
            vanished: hex(VANISHED),
            text: hex(TEXT),
            collision_resolved: hex(COLLISION_RESOLVED),
            collision_open: hex(COLLISION_OPEN),
            safety_wait: hex(SAFETY_WAIT),
            robot_outline: hex(ROBOT_OUTLINE),
            field_of_view: hex(FIELD_OF_VIEW),
            task_done: hex(TASK_DONE),
            robots: ROBOT_PALETTE.iter().map(|&c| hex(c)).collect(),
            plan_alpha: PLAN_ALPHA,
            grid_min_scale: GRID_MIN_SCALE,
            label_min_scale: LABEL_MIN_SCALE,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_colours_differ_from_the_map_colours() {
        let map = [
            BACKGROUND,
            GRID,
            BORDER,
            OBSTACLE,
            APPEARED,
            VANISHED,
            TEXT,
            SAFETY_WAIT,
            FIELD_OF_VIEW,
            TASK_DONE,
        ];
        for (i, c) in ROBOT_PALETTE.iter().enumerate() {
            assert!(!map.contains(c), "robot colour {i} is a map colour");
            assert_eq!(
                ROBOT_PALETTE.iter().filter(|d| *d == c).count(),
                1,
                "robot colour {i} repeats"
            );
        }
        assert_eq!(robot_colour(20), robot_colour(0));
    }

    #[test]
    fn hex_is_upper_case_rrggbb() {
        assert_eq!(hex([0x4D, 0x0A, 0xFF]), "#4D0AFF");
    }
}
