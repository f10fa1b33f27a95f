//! The `keep_connected` rule of the dynamic environment, end to end: on a floor of one-cell
//! aisles, shelves that move anywhere free seal robots off their targets, while shelves that
//! never cut the map leave every robot a way home, and every one arrives. The traces pass the
//! independent validator.

use rhoplan::config::{Config, Profile, Settings};
use rhoplan::map::formats::parse_text_grid;
use rhoplan::map::{Grid, DEFAULT_MAX_CELLS};
use rhoplan::scenario::Scenario;
use rhoplan_testkit::fuzz::run_and_check;

/// A warehouse floor: six rows of seven 4×2 shelf blocks, one-cell aisles between them and a
/// free ring round them (a small warehouse-10-20-10-2-1).
fn floor() -> Grid {
    let aisle = ".".repeat(37);
    let shelves = format!(".{}.", "####.".repeat(7));
    let mut text = format!("{aisle}\n");
    for _ in 0..6 {
        text += &format!("{shelves}\n{shelves}\n{aisle}\n");
    }
    parse_text_grid(&text, DEFAULT_MAX_CELLS).expect("a small map")
}

fn config(keep_connected: bool, seed: u64) -> Config {
    Profile::Scale
        .apply(Settings {
            robots: 40,
            steps: 400,
            change_rate: 2.0,
            dynamic_share: 30.0,
            keep_connected,
            seed,
            ..Settings::default()
        })
        .config()
        .unwrap()
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 32 s unoptimised")]
fn shelves_that_never_cut_the_floor_let_every_robot_home() {
    for seed in [1, 2, 3] {
        let free = config(false, seed);
        let kept = config(true, seed);
        let run = |c: &Config| {
            let scenario = Scenario::from_map(floor(), c, None).expect("a scenario");
            run_and_check(c, scenario).metrics
        };
        let (free, kept) = (run(&free), run(&kept));
        // The free rule seals robots off: robot-steps without any path to the target.
        assert!(free.no_path > 0, "seed {seed}: {free:?}");
        assert_eq!(kept.no_path, 0, "seed {seed}: {kept:?}");
        assert_eq!(kept.arrived, 40, "seed {seed}: {kept:?}");
        assert!(
            kept.replans > 0,
            "seed {seed}: the shelves moved ({kept:?})"
        );
    }
}
