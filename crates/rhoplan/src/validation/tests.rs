//! Tests of the validator: one per rule, and the collection of every violation.

use super::*;
use crate::trace::{TraceCollision, TraceCollisionKind, TraceRobot, TraceStep, Xy};

/// A valid trace on a 5x4 map:
///
/// ```text
///    x 0 1 2 3 4
/// y 0  . . . . .
///   1  . # . . .
///   2  . . . # .
///   3  . . . . .
/// ```
///
/// Robots (start → target): 0 (0,0)→(2,0), 1 (4,3)→(4,1), 2 (0,3)→(0,1), 3 (4,0)→(3,0).
/// Step 1 removes (1,1) and adds (2,2); step 2 changes nothing and carries every optional
/// field; step 3 removes (3,2) and adds (1,1), all robots waiting on their targets.
fn valid() -> Trace {
    let mut trace = Trace::new(5, 4);
    trace.obstacles = vec![[1, 1], [3, 2]];
    trace.robots = [
        ([0, 0], [2, 0]),
        ([4, 3], [4, 1]),
        ([0, 3], [0, 1]),
        ([4, 0], [3, 0]),
    ]
    .into_iter()
    .map(|(start, target)| TraceRobot { start, target })
    .collect();
    let mut step2 = TraceStep::new(2, vec![], vec![], vec![[2, 0], [4, 1], [0, 1], [3, 0]]);
    step2.omega_hat = Some(0.5);
    step2.range = Some(vec![Some(2), None, Some(3), Some(1)]);
    step2.cs = Some(1);
    step2.cf = Some(2);
    step2.collisions = vec![TraceCollision {
        robots: [0, 3],
        kind: TraceCollisionKind::Vertex,
        cell: [3, 0],
        time: 3,
        resolved: true,
    }];
    step2.safety_waits = vec![1];
    step2.replans = vec![3];
    step2.plans = Some(vec![
        vec![[2, 0]],
        vec![[4, 1], [4, 0], [4, 1]],
        vec![[0, 1], [0, 1]],
        vec![[3, 0], [3, 1]],
    ]);
    trace.steps = vec![
        TraceStep::new(
            1,
            vec![[1, 1]],
            vec![[2, 2]],
            vec![[1, 0], [4, 2], [0, 2], [4, 0]],
        ),
        step2,
        TraceStep::new(
            3,
            vec![[3, 2]],
            vec![[1, 1]],
            vec![[2, 0], [4, 1], [0, 1], [3, 0]],
        ),
    ];
    trace
}

fn v(step: Option<u32>, robot: Option<usize>, kind: ViolationKind) -> Violation {
    Violation { step, robot, kind }
}

/// Asserts that `trace` has exactly the one violation `expected`.
fn assert_only(trace: &Trace, expected: Violation) {
    let report = validate(trace);
    assert_eq!(report.violations, vec![expected], "report:\n{report}");
    assert_eq!(report.omitted, 0);
    assert!(!report.is_valid());
}

fn oob(field: CellField, cell: Xy) -> ViolationKind {
    ViolationKind::OutOfBounds { field, cell }
}

#[test]
fn valid_trace_passes() {
    let trace = valid();
    let report = validate(&trace);
    assert!(report.is_valid(), "{report}");
    assert_eq!((report.steps, report.robots), (3, 4));
    assert_eq!(
        report.to_string(),
        "valid: 4 robots, 3 steps, no violations"
    );
}

#[test]
fn valid_trace_survives_json() {
    let trace = valid();
    let json = serde_json::to_string(&trace).unwrap();
    let back: Trace = serde_json::from_str(&json).unwrap();
    assert!(validate(&back).is_valid());
}

#[test]
fn wrong_format() {
    let mut t = valid();
    t.format = "other".to_string();
    assert_only(
        &t,
        v(
            None,
            None,
            ViolationKind::WrongFormat {
                found: "other".to_string(),
            },
        ),
    );
}

#[test]
fn unsupported_version() {
    let mut t = valid();
    t.version = 2;
    assert_only(
        &t,
        v(None, None, ViolationKind::UnsupportedVersion { found: 2 }),
    );
}

#[test]
fn empty_map() {
    let mut t = valid();
    t.width = 0;
    let report = validate(&t);
    assert_eq!(
        report.violations[0],
        v(
            None,
            None,
            ViolationKind::EmptyMap {
                width: 0,
                height: 4
            }
        )
    );
    // Every cell is then out of bounds.
    assert!(report.violations[1..].iter().all(|x| matches!(
        x.kind,
        ViolationKind::OutOfBounds { .. } | ViolationKind::ObstacleCountChanged { .. }
    )));
    assert!(report.violations.len() > 10);
}

#[test]
fn map_too_large() {
    let mut t = valid();
    t.width = 1 << 16;
    t.height = 1 << 16;
    assert_only(
        &t,
        v(
            None,
            None,
            ViolationKind::MapTooLarge {
                width: 1 << 16,
                height: 1 << 16,
            },
        ),
    );
}

#[test]
fn obstacle_out_of_bounds() {
    let mut t = valid();
    t.obstacles.push([5, 0]);
    assert_only(&t, v(None, None, oob(CellField::Obstacle, [5, 0])));
}

#[test]
fn start_out_of_bounds() {
    let mut t = valid();
    t.robots[1].start = [5, 2];
    assert_only(&t, v(None, Some(1), oob(CellField::Start, [5, 2])));
}

#[test]
fn target_out_of_bounds() {
    let mut t = valid();
    t.robots[1].target = [4, 4];
    assert_only(&t, v(None, Some(1), oob(CellField::Target, [4, 4])));
}

#[test]
fn removed_out_of_bounds() {
    let mut t = valid();
    t.steps[2].removed = vec![[9, 9]];
    assert_only(&t, v(Some(3), None, oob(CellField::Removed, [9, 9])));
}

#[test]
fn added_out_of_bounds() {
    let mut t = valid();
    t.steps[2].added = vec![[0, 9]];
    assert_only(&t, v(Some(3), None, oob(CellField::Added, [0, 9])));
}

#[test]
fn position_out_of_bounds() {
    let mut t = valid();
    t.steps[2].positions[1] = [5, 1];
    assert_only(&t, v(Some(3), Some(1), oob(CellField::Position, [5, 1])));
}

#[test]
fn plan_out_of_bounds() {
    let mut t = valid();
    t.steps[1].plans.as_mut().unwrap()[1] = vec![[4, 1], [5, 1]];
    assert_only(&t, v(Some(2), Some(1), oob(CellField::Plan, [5, 1])));
}

#[test]
fn collision_cell_out_of_bounds() {
    let mut t = valid();
    t.steps[1].collisions[0].cell = [3, 4];
    assert_only(&t, v(Some(2), None, oob(CellField::Collision, [3, 4])));
}

#[test]
fn duplicate_obstacle() {
    let mut t = valid();
    t.obstacles.push([1, 1]);
    assert_only(
        &t,
        v(
            None,
            None,
            ViolationKind::DuplicateObstacle { cell: [1, 1] },
        ),
    );
}

#[test]
fn start_on_obstacle() {
    let mut t = valid();
    t.robots[0].start = [1, 1];
    assert_only(
        &t,
        v(
            None,
            Some(0),
            ViolationKind::StartOnObstacle { cell: [1, 1] },
        ),
    );
}

#[test]
fn target_on_obstacle() {
    let mut t = valid();
    t.robots[2].target = [3, 2];
    assert_only(
        &t,
        v(
            None,
            Some(2),
            ViolationKind::TargetOnObstacle { cell: [3, 2] },
        ),
    );
}

#[test]
fn shared_start() {
    let mut t = valid();
    t.robots[2].start = [0, 0];
    t.steps[0].positions[2] = [0, 1];
    assert_only(
        &t,
        v(
            None,
            Some(0),
            ViolationKind::SharedStart {
                other: 2,
                cell: [0, 0],
            },
        ),
    );
}

#[test]
fn shared_target() {
    let mut t = valid();
    t.robots[2].target = [2, 0];
    assert_only(
        &t,
        v(
            None,
            Some(0),
            ViolationKind::SharedTarget {
                other: 2,
                cell: [2, 0],
            },
        ),
    );
}

#[test]
fn step_number() {
    let mut t = valid();
    t.steps[1].t = 5;
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::StepNumber {
                expected: 2,
                found: 5,
            },
        ),
    );
    // Two steps swapped: both are reported.
    let mut t = valid();
    t.steps[0].t = 2;
    t.steps[1].t = 1;
    let report = validate(&t);
    let numbered: Vec<_> = report
        .violations
        .iter()
        .filter(|x| matches!(x.kind, ViolationKind::StepNumber { .. }))
        .map(|x| x.step)
        .collect();
    assert_eq!(numbered, vec![Some(1), Some(2)]);
}

#[test]
fn removed_not_obstacle() {
    let mut t = valid();
    t.steps[2].removed = vec![[4, 0]];
    assert_only(
        &t,
        v(
            Some(3),
            None,
            ViolationKind::RemovedNotObstacle { cell: [4, 0] },
        ),
    );
}

#[test]
fn added_already_obstacle() {
    let mut t = valid();
    t.steps[2].added = vec![[2, 2]];
    assert_only(
        &t,
        v(
            Some(3),
            None,
            ViolationKind::AddedAlreadyObstacle { cell: [2, 2] },
        ),
    );
}

#[test]
fn removed_and_added() {
    let mut t = valid();
    t.steps[2].added = vec![[3, 2]];
    assert_only(
        &t,
        v(
            Some(3),
            None,
            ViolationKind::RemovedAndAdded { cell: [3, 2] },
        ),
    );
}

#[test]
fn removed_twice() {
    let mut t = valid();
    t.steps[2].removed = vec![[3, 2], [3, 2]];
    t.steps[2].added = vec![[1, 1], [1, 3]];
    assert_only(
        &t,
        v(
            Some(3),
            None,
            ViolationKind::DuplicateChange {
                field: CellField::Removed,
                cell: [3, 2],
            },
        ),
    );
}

#[test]
fn added_twice() {
    let mut t = valid();
    t.steps[2].removed = vec![[3, 2], [2, 2]];
    t.steps[2].added = vec![[1, 1], [1, 1]];
    assert_only(
        &t,
        v(
            Some(3),
            None,
            ViolationKind::DuplicateChange {
                field: CellField::Added,
                cell: [1, 1],
            },
        ),
    );
}

#[test]
fn added_on_robot() {
    let mut t = valid();
    // Robot 1 stands on (4, 3) before step 1's moves.
    t.steps[0].added = vec![[4, 3]];
    assert_only(
        &t,
        v(
            Some(1),
            Some(1),
            ViolationKind::AddedOnRobot { cell: [4, 3] },
        ),
    );
}

#[test]
fn added_on_target() {
    let mut t = valid();
    // Robot 2's target becomes an obstacle at step 1 and is freed again at step 2.
    t.steps[0].added = vec![[0, 1]];
    t.steps[1].removed = vec![[0, 1]];
    t.steps[1].added = vec![[2, 2]];
    assert_only(
        &t,
        v(
            Some(1),
            Some(2),
            ViolationKind::AddedOnTarget { cell: [0, 1] },
        ),
    );
}

#[test]
fn obstacle_count_changed() {
    let mut t = valid();
    t.steps[1].added = vec![[1, 3]];
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::ObstacleCountChanged {
                removed: 0,
                added: 1,
            },
        ),
    );
}

#[test]
fn position_count() {
    let mut t = valid();
    t.steps[2].positions.pop();
    assert_only(
        &t,
        v(
            Some(3),
            None,
            ViolationKind::PositionCount {
                expected: 4,
                found: 3,
            },
        ),
    );
}

#[test]
fn on_obstacle() {
    let mut t = valid();
    t.steps[2].positions[2] = [1, 1];
    assert_only(
        &t,
        v(Some(3), Some(2), ViolationKind::OnObstacle { cell: [1, 1] }),
    );
}

#[test]
fn too_long_move() {
    let mut t = valid();
    t.steps[2].positions[2] = [0, 3];
    assert_only(
        &t,
        v(
            Some(3),
            Some(2),
            ViolationKind::TooLongMove {
                from: [0, 1],
                to: [0, 3],
            },
        ),
    );
    // A diagonal move is two cells too.
    let mut t = valid();
    t.steps[2].positions[2] = [1, 2];
    assert_only(
        &t,
        v(
            Some(3),
            Some(2),
            ViolationKind::TooLongMove {
                from: [0, 1],
                to: [1, 2],
            },
        ),
    );
}

#[test]
fn vertex_collision() {
    let mut t = valid();
    t.steps[2].positions[3] = [2, 0];
    assert_only(
        &t,
        v(
            Some(3),
            Some(0),
            ViolationKind::VertexCollision {
                other: 3,
                cell: [2, 0],
            },
        ),
    );
}

#[test]
fn vertex_collision_of_three() {
    let mut t = valid();
    t.steps.truncate(2);
    // Step 3: robot 0 moves east onto robot 3's cell while robot 1 moves north; step 4:
    // robot 1 moves west onto the same cell, making three robots on (3, 0).
    t.steps.push(TraceStep::new(
        3,
        vec![],
        vec![],
        vec![[3, 0], [4, 0], [0, 1], [3, 0]],
    ));
    t.steps.push(TraceStep::new(
        4,
        vec![],
        vec![],
        vec![[3, 0], [3, 0], [0, 1], [3, 0]],
    ));
    let report = validate(&t);
    assert_eq!(
        report.violations,
        vec![
            v(
                Some(3),
                Some(0),
                ViolationKind::VertexCollision {
                    other: 3,
                    cell: [3, 0]
                }
            ),
            v(
                Some(4),
                Some(0),
                ViolationKind::VertexCollision {
                    other: 1,
                    cell: [3, 0]
                }
            ),
            v(
                Some(4),
                Some(0),
                ViolationKind::VertexCollision {
                    other: 3,
                    cell: [3, 0]
                }
            ),
        ],
        "{report}"
    );
}

#[test]
fn swap_collision() {
    let mut t = valid();
    t.steps[2].positions[0] = [3, 0];
    t.steps[2].positions[3] = [2, 0];
    assert_only(
        &t,
        v(
            Some(3),
            Some(0),
            ViolationKind::SwapCollision {
                other: 3,
                from: [2, 0],
                to: [3, 0],
            },
        ),
    );
}

#[test]
fn following_is_not_a_swap() {
    let mut t = valid();
    // Robot 3 moves west onto (2, 0) while robot 0 moves south off it: allowed.
    t.steps[2].positions[0] = [2, 1];
    t.steps[2].positions[3] = [2, 0];
    assert!(validate(&t).is_valid());
}

/// `valid()` with robot 3 following robot 0 at step 3 (onto (2, 0), which robot 0 leaves)
/// and, with `reverse`, robot 0 following robot 3 instead (onto (3, 0)); under the following
/// rule `rule` (`None`: no rule named).
fn following(rule: Option<&str>, reverse: bool) -> Trace {
    let mut t = valid();
    if reverse {
        t.steps[2].positions[0] = [3, 0];
        t.steps[2].positions[3] = [3, 1];
    } else {
        t.steps[2].positions[0] = [2, 1];
        t.steps[2].positions[3] = [2, 0];
    }
    t.info = Some(crate::trace::TraceInfo {
        policy: "fixed:1".into(),
        change_rate: 5.0,
        seed: 1,
        resolution: true,
        visibility: None,
        communication: None,
        motion: Some("pibt".into()),
        tasks: None,
        following: rule.map(str::to_string),
        revealed: false,
    });
    t
}

#[test]
fn following_obeys_the_rule_the_trace_names() {
    let forbidden = |robot, other, from, to, rule: &str| {
        v(
            Some(3),
            Some(robot),
            ViolationKind::ForbiddenFollowing {
                other,
                from,
                to,
                rule: rule.into(),
            },
        )
    };
    for reverse in [false, true] {
        assert!(validate(&following(None, reverse)).is_valid());
        assert!(validate(&following(Some("any"), reverse)).is_valid());
    }
    // index_order: a higher index may follow a lower one, not the other way round.
    assert!(validate(&following(Some("index_order"), false)).is_valid());
    assert_only(
        &following(Some("index_order"), true),
        forbidden(0, 3, [2, 0], [3, 0], "index_order"),
    );
    // never: neither.
    assert_only(
        &following(Some("never"), false),
        forbidden(3, 0, [3, 0], [2, 0], "never"),
    );
    assert_only(
        &following(Some("never"), true),
        forbidden(0, 3, [2, 0], [3, 0], "never"),
    );
    // A rule the validator does not know is named, and the moves are checked as `any`.
    assert_only(
        &following(Some("after_you"), true),
        v(
            None,
            None,
            ViolationKind::UnknownFollowing {
                found: "after_you".into(),
            },
        ),
    );
    assert!(!ViolationKind::UnknownFollowing { found: "x".into() }.is_motion());
    assert!(forbidden(0, 3, [2, 0], [3, 0], "never").kind.is_motion());
}

#[test]
fn range_count() {
    let mut t = valid();
    t.steps[1].range.as_mut().unwrap().pop();
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::RangeCount {
                expected: 4,
                found: 3,
            },
        ),
    );
}

#[test]
fn plan_count() {
    let mut t = valid();
    t.steps[1].plans.as_mut().unwrap().pop();
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::PlanCount {
                expected: 4,
                found: 3,
            },
        ),
    );
}

#[test]
fn empty_plan() {
    let mut t = valid();
    t.steps[1].plans.as_mut().unwrap()[0].clear();
    assert_only(&t, v(Some(2), Some(0), ViolationKind::EmptyPlan));
}

#[test]
fn plan_start() {
    let mut t = valid();
    t.steps[1].plans.as_mut().unwrap()[1][0] = [4, 0];
    assert_only(
        &t,
        v(
            Some(2),
            Some(1),
            ViolationKind::PlanStart {
                position: [4, 1],
                first: [4, 0],
            },
        ),
    );
}

#[test]
fn plan_jump() {
    let mut t = valid();
    t.steps[1].plans.as_mut().unwrap()[1] = vec![[4, 1], [4, 3]];
    assert_only(
        &t,
        v(
            Some(2),
            Some(1),
            ViolationKind::PlanJump {
                index: 1,
                from: [4, 1],
                to: [4, 3],
            },
        ),
    );
}

#[test]
fn views_and_groups() {
    let mut t = valid();
    t.steps[1].groups = Some(vec![0, 0, 2, 2]);
    t.steps[1].views = Some(vec![vec![[0, 0, 2], [1, 0, 4]], vec![], vec![], vec![]]);
    assert!(validate(&t).is_valid());
    t.steps[1].groups = Some(vec![0]);
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::ViewCount {
                list: "groups",
                expected: 4,
                found: 1,
            },
        ),
    );
    let mut t = valid();
    t.steps[1].views = Some(vec![vec![[3, 2, 5]], vec![[0, 3, 1]], vec![], vec![]]);
    let report = validate(&t);
    assert_eq!(report.violations.len(), 2, "{report}");
    assert!(report.violations.iter().all(|x| matches!(
        x.kind,
        ViolationKind::OutOfBounds {
            field: CellField::View,
            ..
        }
    )));
}

#[test]
fn robot_index() {
    let mut t = valid();
    t.steps[1].safety_waits = vec![4];
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::RobotIndex {
                list: RobotList::SafetyWaits,
                index: 4,
            },
        ),
    );
    let mut t = valid();
    t.steps[0].diversions = vec![4];
    assert_only(
        &t,
        v(
            Some(1),
            None,
            ViolationKind::RobotIndex {
                list: RobotList::Diversions,
                index: 4,
            },
        ),
    );
    let mut t = valid();
    t.steps[1].replans = vec![7];
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::RobotIndex {
                list: RobotList::Replans,
                index: 7,
            },
        ),
    );
    let mut t = valid();
    t.steps[1].surprises = vec![4];
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::RobotIndex {
                list: RobotList::Surprises,
                index: 4,
            },
        ),
    );
    let mut t = valid();
    t.steps[1].groups = Some(vec![0, 0, 2, 9]);
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::RobotIndex {
                list: RobotList::Groups,
                index: 9,
            },
        ),
    );
    let mut t = valid();
    t.steps[1].collisions[0].robots = [0, 4];
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::RobotIndex {
                list: RobotList::Collisions,
                index: 4,
            },
        ),
    );
}

#[test]
fn collision_same_robot() {
    let mut t = valid();
    t.steps[1].collisions[0].robots = [3, 3];
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::CollisionSameRobot { index: 3 },
        ),
    );
}

#[test]
fn violation_display() {
    let x = v(
        Some(12),
        Some(3),
        ViolationKind::TooLongMove {
            from: [4, 5],
            to: [6, 5],
        },
    );
    assert_eq!(
        x.to_string(),
        "step 12, robot 3: moves from (4, 5) to (6, 5), more than one cell"
    );
    let y = v(None, None, ViolationKind::UnsupportedVersion { found: 2 });
    assert_eq!(
        y.to_string(),
        "trace: version 2 is not supported (expected 1)"
    );
    let mut t = valid();
    t.steps[2].positions[0] = [3, 0];
    t.steps[2].positions[3] = [2, 0];
    t.version = 2;
    assert_eq!(
        validate(&t).to_string(),
        "trace: version 2 is not supported (expected 1)\n\
         step 3, robot 0: swap collision with robot 3: moves from (2, 0) to (3, 0) while \
         robot 3 moves back"
    );
}

#[test]
fn all_violations_collected_and_capped() {
    let mut t = valid();
    // Robot 0 jumps back and forth between (0, 3) and (2, 0) every step.
    t.steps.truncate(3);
    for s in 4..=1503 {
        let p = if s % 2 == 0 { [0, 3] } else { [2, 0] };
        t.steps.push(TraceStep::new(
            s,
            vec![],
            vec![],
            vec![p, [4, 1], [0, 1], [3, 0]],
        ));
    }
    let report = validate(&t);
    assert_eq!(report.violations.len(), MAX_VIOLATIONS);
    assert_eq!(report.omitted, 1500 - MAX_VIOLATIONS);
    assert_eq!(report.violations[0].step, Some(4));
    assert!(report
        .to_string()
        .ends_with(&format!("\nand {} more violations", 1500 - MAX_VIOLATIONS)));
}

/// 2,000 robots in 40 rows of 50 move east in lockstep for 50 steps on a 100x100 map,
/// each following the robot ahead of it, while obstacles on the last row move.
#[test]
fn many_robots_in_lockstep() {
    let (w, h) = (100u32, 100u32);
    let mut t = Trace::new(w, h);
    let rows: Vec<u32> = (0..40).map(|r| 2 * r).collect();
    let mut cells = Vec::new();
    for &y in &rows {
        for x in 0..50 {
            cells.push([x, y]);
        }
    }
    t.robots = cells
        .iter()
        .map(|&[x, y]| TraceRobot {
            start: [x, y],
            target: [x + 50, y],
        })
        .collect();
    t.obstacles = (0..w).step_by(2).map(|x| [x, h - 1]).collect();
    for s in 1..=50u32 {
        // Shift the obstacle pattern of the last row by one cell each step.
        let (old, new) = if s % 2 == 1 { (0, 1) } else { (1, 0) };
        let removed = (old..w).step_by(2).map(|x| [x, h - 1]).collect();
        let added = (new..w).step_by(2).map(|x| [x, h - 1]).collect();
        let positions = cells.iter().map(|&[x, y]| [x + s, y]).collect();
        t.steps.push(TraceStep::new(s, removed, added, positions));
    }
    assert_eq!(t.robots.len(), 2000);
    let report = validate(&t);
    assert!(report.is_valid(), "{report}");
    assert_eq!((report.robots, report.steps), (2000, 50));

    // The same run with robot 0 jumping two cells onto robot 1 at step 25 is caught.
    t.steps[24].positions[0] = [26, 0];
    let report = validate(&t);
    assert_eq!(
        report.violations,
        vec![
            v(
                Some(25),
                Some(0),
                ViolationKind::TooLongMove {
                    from: [24, 0],
                    to: [26, 0]
                }
            ),
            v(
                Some(25),
                Some(0),
                ViolationKind::VertexCollision {
                    other: 1,
                    cell: [26, 0]
                }
            ),
        ]
    );
}

#[test]
fn without_motion_keeps_every_rule_but_the_motion_ones() {
    let mut t = valid();
    // Motion: a vertex collision at step 3 and a jump at step 1.
    t.steps[2].positions[3] = [2, 0];
    t.steps[0].positions[2] = [0, 0];
    let all = validate(&t);
    assert!(all.violations.iter().all(|v| v.kind.is_motion()));
    assert!(all.violations.len() >= 2, "{all}");
    let drawable = validate_without_motion(&t);
    assert!(drawable.is_valid(), "{drawable}");
    // Form: a removed cell that is no obstacle is reported by both.
    t.steps[1].removed = vec![[4, 3]];
    let drawable = validate_without_motion(&t);
    assert_eq!(drawable.violations.len(), 2, "{drawable}");
    assert!(drawable.violations.iter().all(|v| !v.kind.is_motion()));
    assert!(validate(&t).violations.len() > drawable.violations.len());
}

/// `valid()` with lifelong tasks at step 2, where every robot stands on its target: the
/// robots and next targets given.
fn with_tasks(tasks: &[(u32, Xy)]) -> Trace {
    let mut t = valid();
    t.steps[1].tasks = tasks
        .iter()
        .map(|&(robot, target)| crate::trace::TraceTask { robot, target })
        .collect();
    t
}

#[test]
fn finished_tasks_move_the_targets() {
    let mut t = with_tasks(&[(0, [2, 3]), (3, [1, 3])]);
    assert!(validate(&t).is_valid(), "{}", validate(&t));
    // Robot 0 leaves its old target at step 3; at step 4 the old target may become an
    // obstacle, the new one may not.
    t.steps[2].positions[0] = [2, 1];
    let mut step4 = TraceStep::new(4, vec![[1, 1]], vec![[2, 0]], t.steps[2].positions.clone());
    t.steps.push(step4.clone());
    assert!(validate(&t).is_valid(), "{}", validate(&t));
    step4.added = vec![[2, 3]];
    t.steps[3] = step4;
    assert_only(
        &t,
        v(
            Some(4),
            Some(0),
            ViolationKind::AddedOnTarget { cell: [2, 3] },
        ),
    );
}

#[test]
fn a_task_is_finished_only_on_the_target() {
    let mut t = valid();
    t.steps[0].tasks = vec![crate::trace::TraceTask {
        robot: 0,
        target: [2, 3],
    }];
    assert_only(
        &t,
        v(
            Some(1),
            Some(0),
            ViolationKind::TaskNotFinished {
                target: [2, 0],
                position: [1, 0],
            },
        ),
    );
}

#[test]
fn task_targets_are_free_inside_and_nobody_elses() {
    assert_only(
        &with_tasks(&[(0, [4, 1])]),
        v(
            Some(2),
            Some(0),
            ViolationKind::SharedTarget {
                other: 1,
                cell: [4, 1],
            },
        ),
    );
    assert_only(
        &with_tasks(&[(0, [2, 2])]),
        v(
            Some(2),
            Some(0),
            ViolationKind::TargetOnObstacle { cell: [2, 2] },
        ),
    );
    assert_only(
        &with_tasks(&[(0, [9, 9])]),
        v(Some(2), Some(0), oob(CellField::Task, [9, 9])),
    );
}

#[test]
fn tasks_in_robot_order_and_of_real_robots() {
    assert_only(
        &with_tasks(&[(1, [2, 3]), (0, [1, 3])]),
        v(Some(2), Some(0), ViolationKind::TaskOrder),
    );
    assert_only(
        &with_tasks(&[(9, [2, 3])]),
        v(
            Some(2),
            None,
            ViolationKind::RobotIndex {
                list: RobotList::Tasks,
                index: 9,
            },
        ),
    );
}

/// Robots that turn on an empty 4×3 map: robot 0 from (0, 0) facing east turns right (to
/// south) and drives down; robot 1 from (3, 0) facing south drives down, then turns left to
/// face east.
///
/// ```text
/// t  0: 0 (0,0) E   1 (3,0) S
/// t  1: 0 (0,0) S   1 (3,1) S
/// t  2: 0 (0,1) S   1 (3,1) E
/// t  3: 0 (0,2) S   1 (3,1) E
/// ```
fn turning() -> Trace {
    let mut trace = Trace::new(4, 3);
    trace.robots = vec![
        TraceRobot {
            start: [0, 0],
            target: [0, 2],
        },
        TraceRobot {
            start: [3, 0],
            target: [3, 1],
        },
    ];
    trace.headings = Some("ES".into());
    let step = |t: u32, positions: Vec<Xy>, headings: &str| {
        let mut s = TraceStep::new(t, vec![], vec![], positions);
        s.headings = Some(headings.into());
        s
    };
    trace.steps = vec![
        step(1, vec![[0, 0], [3, 1]], "SS"),
        step(2, vec![[0, 1], [3, 1]], "SE"),
        step(3, vec![[0, 2], [3, 1]], "SE"),
    ];
    trace
}

#[test]
fn robots_that_turn_validate() {
    let report = validate(&turning());
    assert!(report.is_valid(), "{report}");
}

#[test]
fn a_forward_move_against_the_heading_is_refused() {
    // Robot 0 drives south at step 1 while it still faces east.
    let mut t = turning();
    t.steps[0].positions[0] = [0, 1];
    t.steps[1].positions[0] = [0, 2];
    t.steps[2].positions[0] = [0, 2];
    assert_only(
        &t,
        v(
            Some(1),
            Some(0),
            ViolationKind::MoveAgainstHeading {
                from: [0, 0],
                to: [0, 1],
                heading: 'E',
            },
        ),
    );
    // Turning while driving is refused too: it leaves facing east, arrives facing south.
    let mut t = turning();
    t.headings = Some("SS".into());
    t.steps[0].headings = Some("ES".into());
    t.steps[0].positions[0] = [0, 1];
    t.steps[1].positions[0] = [0, 2];
    t.steps[1].headings = Some("SE".into());
    assert!(validate(&t)
        .violations
        .iter()
        .any(|x| matches!(x.kind, ViolationKind::MoveAgainstHeading { .. })));
}

#[test]
fn a_turn_of_180_degrees_in_one_step_is_refused() {
    let mut t = turning();
    t.steps[0].headings = Some("WS".into());
    t.steps[1].headings = Some("SE".into());
    let report = validate(&t);
    assert_eq!(
        report.violations[0],
        v(
            Some(1),
            Some(0),
            ViolationKind::TurnTooFar { from: 'E', to: 'W' }
        ),
        "{report}"
    );
}

#[test]
fn a_swap_of_turning_robots_is_a_swap() {
    // Two robots face each other in a corridor and drive through each other.
    let mut t = Trace::new(2, 1);
    t.robots = vec![
        TraceRobot {
            start: [0, 0],
            target: [1, 0],
        },
        TraceRobot {
            start: [1, 0],
            target: [0, 0],
        },
    ];
    t.headings = Some("EW".into());
    let mut s = TraceStep::new(1, vec![], vec![], vec![[1, 0], [0, 0]]);
    s.headings = Some("EW".into());
    t.steps = vec![s];
    let report = validate(&t);
    assert!(
        report
            .violations
            .iter()
            .any(|x| matches!(x.kind, ViolationKind::SwapCollision { .. })),
        "{report}"
    );
}

#[test]
fn headings_of_the_wrong_form_are_named() {
    let mut t = turning();
    t.steps[1].headings = Some("S".into());
    assert_only(
        &t,
        v(
            Some(2),
            None,
            ViolationKind::HeadingCount {
                expected: 2,
                found: 1,
            },
        ),
    );
    let mut t = turning();
    t.steps[2].headings = None;
    assert_only(&t, v(Some(3), None, ViolationKind::HeadingsMissing));
    let mut t = turning();
    t.headings = Some("EX".into());
    assert_only(
        &t,
        v(None, Some(1), ViolationKind::BadHeading { found: 'X' }),
    );
    let mut t = turning();
    t.headings = None;
    assert_only(&t, v(Some(1), None, ViolationKind::HeadingsWithoutStart));
    // A grid trace is untouched by the rules.
    assert!(validate(&valid()).is_valid());
}
