//! The rules of robots that turn, on a trace with headings (`headings` at t = 0 and at each
//! step): one heading letter per robot (`E`, `S`, `W`, `N`: +x, +y, −x, −y); a robot that
//! changes cell moves to the cell ahead of its heading before the step and keeps that
//! heading; one that stays keeps its heading or turns it by 90°. The cells themselves are
//! checked by the replay; here only what the headings add, from the trace's positions alone.

use super::{Collector, ViolationKind};
use crate::trace::{Trace, Xy};

/// A heading letter as a direction (dx, dy), or `None` for another character.
fn direction(letter: char) -> Option<(i64, i64)> {
    match letter {
        'E' => Some((1, 0)),
        'S' => Some((0, 1)),
        'W' => Some((-1, 0)),
        'N' => Some((0, -1)),
        _ => None,
    }
}

/// The headings of one moment, or the violations that make them unreadable.
fn read(
    letters: Option<&str>,
    robots: usize,
    at: Option<u32>,
    out: &mut Collector,
) -> Option<Vec<(i64, i64)>> {
    let Some(letters) = letters else {
        out.push(at, None, ViolationKind::HeadingsMissing);
        return None;
    };
    let found = letters.chars().count();
    if found != robots {
        out.push(
            at,
            None,
            ViolationKind::HeadingCount {
                expected: robots,
                found,
            },
        );
        return None;
    }
    let mut headings = Vec::with_capacity(robots);
    let mut ok = true;
    for (k, c) in letters.chars().enumerate() {
        match direction(c) {
            Some(d) => headings.push(d),
            None => {
                out.push(at, Some(k), ViolationKind::BadHeading { found: c });
                ok = false;
            }
        }
    }
    ok.then_some(headings)
}

/// Check the headings of `trace`, if it has any (a trace without `headings` at t = 0 is of
/// robots on the grid: then no step may have them either).
pub(super) fn check(trace: &Trace, out: &mut Collector) {
    let robots = trace.robots.len();
    if trace.headings.is_none() {
        for (s, step) in trace.steps.iter().enumerate() {
            if step.headings.is_some() {
                let t = u32::try_from(s + 1).unwrap_or(u32::MAX);
                out.push(Some(t), None, ViolationKind::HeadingsWithoutStart);
                return;
            }
        }
        return;
    }
    let Some(mut headings) = read(trace.headings.as_deref(), robots, None, out) else {
        return;
    };
    let mut cells: Vec<Xy> = trace.robots.iter().map(|r| r.start).collect();
    for (s, step) in trace.steps.iter().enumerate() {
        let t = Some(u32::try_from(s + 1).unwrap_or(u32::MAX));
        let Some(after) = read(step.headings.as_deref(), robots, t, out) else {
            return;
        };
        for k in 0..robots.min(step.positions.len()) {
            let (from, to) = (cells[k], step.positions[k]);
            let (h, g) = (headings[k], after[k]);
            if from != to {
                let ahead = (i64::from(from[0]) + h.0, i64::from(from[1]) + h.1);
                if ahead != (i64::from(to[0]), i64::from(to[1])) || g != h {
                    out.push(
                        t,
                        Some(k),
                        ViolationKind::MoveAgainstHeading {
                            from,
                            to,
                            heading: letter(h),
                        },
                    );
                }
            } else if g == (-h.0, -h.1) {
                out.push(
                    t,
                    Some(k),
                    ViolationKind::TurnTooFar {
                        from: letter(h),
                        to: letter(g),
                    },
                );
            }
            cells[k] = to;
        }
        headings = after;
    }
}

/// The letter of a direction.
fn letter(d: (i64, i64)) -> char {
    match d {
        (1, 0) => 'E',
        (0, 1) => 'S',
        (-1, 0) => 'W',
        _ => 'N',
    }
}
