//! Tests of the study as data: run list, seeds, policies, records, statistics, tables.

use super::runs::splitmix64;
use super::*;
use crate::map::{Grid, Position};
use crate::metrics::{RunMetrics, RANKS};
use crate::range::RangeRule;

fn small() -> Study {
    Study {
        width: 16,
        height: 16,
        robots: 6,
        rates: vec![0.0, 5.0, 30.0],
        steps: 25,
        sims: 2,
        ..Study::default()
    }
}

#[test]
fn seeds_are_stable_and_distinct() {
    // Pinned: a change of the derivation changes every published result.
    const PINNED: u64 = 0x5e41_ab08_7439_611e; // splitmix64(splitmix64(1) ^ 0)
    assert_eq!(run_seed(1, 0), PINNED);
    let mut seen = std::collections::HashSet::new();
    for master in [0, 1, 2] {
        for sim in 0..500 {
            assert!(seen.insert(run_seed(master, sim)), "{master} {sim}");
        }
    }
    // Common random numbers: the same seed for a simulation at every ω, in both stages
    // and under every policy.
    let s = small();
    let runs = s.runs();
    for sim in 0..s.sims {
        let seeds: std::collections::BTreeSet<u64> = runs
            .iter()
            .filter(|k| k.sim == sim)
            .map(|k| s.seed_of(k))
            .collect();
        assert_eq!(seeds.len(), 1, "sim {sim}: {seeds:?}");
    }
    let of_sim = |sim| s.seed_of(runs.iter().find(|k| k.sim == sim).unwrap());
    assert_ne!(of_sim(0), of_sim(1));
}

#[test]
fn splitmix_matches_the_reference() {
    // First outputs of the reference splitmix64 seeded with 0 (state advanced by the
    // golden gamma before mixing).
    assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
    assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
}

#[test]
fn run_list_is_canonical_and_shards_partition_it() {
    let s = small();
    let runs = s.runs();
    assert_eq!(runs.len(), 3 * 2 + 3 * 12 * 2);
    assert!(
        runs.windows(2).all(|w| w[0] < w[1]),
        "sorted, no duplicates"
    );
    for n in 1..5 {
        let mut all: Vec<RunKey> = (1..=n)
            .flat_map(|k| s.shard_runs(Some(Shard { index: k, count: n })))
            .collect();
        all.sort();
        let expected: Vec<RunKey> = runs
            .iter()
            .copied()
            .filter(|k| !s.needs_derived_table(k) && !s.needs_empirical_table(k))
            .collect();
        assert_eq!(all, expected, "{n} shards");
        let sizes: Vec<usize> = (1..=n)
            .map(|k| s.shard_runs(Some(Shard { index: k, count: n })).len())
            .collect();
        let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
        assert!(hi - lo <= 1, "balanced: {sizes:?}");
    }
    assert_eq!(s.shard_runs(None), runs);
}

#[test]
fn shards_parse() {
    assert_eq!(
        "2/3".parse::<Shard>().unwrap(),
        Shard { index: 2, count: 3 }
    );
    for bad in ["3/2", "0/2", "1/0", "1", "a/b", "-1/2", ""] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
}

#[test]
fn policies_parse_with_the_derived_one() {
    for s in [
        "none",
        "fixed:2",
        "adaptive",
        "adaptive-derived",
        "window:5",
        "window:adaptive",
        "adaptive-empirical",
        "window-derived",
        "fixed:1@either",
        "adaptive-derived@both",
        "window:5@either",
    ] {
        assert_eq!(s.parse::<StudyPolicy>().unwrap().to_string(), s);
    }
    let e = "lazy".parse::<StudyPolicy>().unwrap_err().to_string();
    assert!(
        e.contains("adaptive-derived") && e.contains("window-derived"),
        "{e}"
    );
    assert!("fixed:0".parse::<StudyPolicy>().is_err());
    assert!("fixed:1@any".parse::<StudyPolicy>().is_err());
    let p: StudyPolicy = "fixed:1@either".parse().unwrap();
    assert_eq!(p.rule, Some(RangeRule::Either));
    assert_eq!(p.label(), "fixed ρ = 1, rule either");
}

#[test]
fn the_derived_window_runs_the_window_table_of_stage_one() {
    use crate::range::{OmegaSource, RangePolicy, RangeTable, WindowSize};
    let s = Study {
        policies: vec!["window-derived".parse().unwrap()],
        ..small()
    };
    let key = s
        .runs()
        .into_iter()
        .find(|k| k.stage == Stage::Algorithm)
        .unwrap();
    assert!(s.needs_derived_table(&key));
    assert!(matches!(
        s.config(&key, &Tables::default()),
        Err(StudyError::NoDerivedTable)
    ));
    let table = RangeTable::new(vec![(3.0, 9), (100.0, 2)]).unwrap();
    let tables = Tables {
        derived_window: Some(table.clone()),
        ..Tables::default()
    };
    let config = s.config(&key, &tables).unwrap();
    let range = &config.avoidance.as_ref().unwrap().range;
    assert_eq!(
        *range,
        crate::config::RangeSettings::AdaptiveWindow {
            omega: OmegaSource::Estimated,
            table,
        }
    );
    assert_eq!(
        config.range_policy(),
        RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Estimated))
    );
}

#[test]
fn a_policy_runs_under_its_own_rule_or_the_studys() {
    let s = Study {
        policies: vec![
            "none".parse().unwrap(),
            "fixed:1".parse().unwrap(),
            "fixed:1@either".parse().unwrap(),
        ],
        range_rule: RangeRule::Both,
        ..small()
    };
    let rule_of = |policy| {
        let key = RunKey {
            stage: Stage::Algorithm,
            rate: 0,
            policy,
            motion: 0,
            sim: 0,
        };
        s.config(&key, &Tables::default())
            .unwrap()
            .avoidance
            .unwrap()
            .range_rule
    };
    assert_eq!(
        [rule_of(0), rule_of(1), rule_of(2)],
        [RangeRule::Both, RangeRule::Both, RangeRule::Either]
    );
    let either = Study {
        range_rule: RangeRule::Either,
        ..s.clone()
    };
    let key = RunKey {
        stage: Stage::Algorithm,
        rate: 0,
        policy: 1,
        motion: 0,
        sim: 0,
    };
    assert_eq!(
        either
            .config(&key, &Tables::default())
            .unwrap()
            .avoidance
            .unwrap()
            .range_rule,
        RangeRule::Either
    );
    assert!(!s.same_as(&either));
    // The empirical table needs none and a fixed range.
    let lone = Study {
        policies: vec!["adaptive-empirical".parse().unwrap()],
        ..small()
    };
    assert!(lone.validate().is_err());
}

#[test]
fn the_empirical_table_takes_the_smallest_range_within_the_tolerance() {
    // none, fixed:1, fixed:2 at two rates; per sim the safety waits and sum of costs.
    let s = Study {
        rates: vec![0.0, 10.0],
        sims: 4,
        policies: vec![
            "none".parse().unwrap(),
            "fixed:1".parse().unwrap(),
            "fixed:2".parse().unwrap(),
        ],
        tolerance: Tolerance {
            safety_waits: 1.0,
            sum_of_costs: 0.5,
        },
        ..small()
    };
    // (rate, policy) → (safety waits, sum of costs) in every simulation.
    let price = |rate: usize, policy: usize| match (rate, policy) {
        (_, 0) => (0, 1000),
        (0, 1) => (1, 1004), // within: +1 wait, +0.4 %
        (0, 2) => (0, 1000),
        (1, 1) => (3, 1000), // +3 waits: out
        (1, 2) => (0, 1010), // +1 %: out
        _ => unreachable!(),
    };
    let mut records = Vec::new();
    for rate in 0..2 {
        for policy in 0..3 {
            for sim in 0..4 {
                let (waits, cost) = price(rate, policy);
                let key = RunKey {
                    stage: Stage::Algorithm,
                    rate,
                    policy,
                    motion: 0,
                    sim,
                };
                let metrics = RunMetrics {
                    safety_waits: waits,
                    sum_of_costs: cost,
                    ..RunMetrics::default()
                };
                let record = RunRecord {
                    stage: 2,
                    policy: Some(s.policies[policy].to_string()),
                    motion: None,
                    omega: s.rates[rate],
                    sim,
                    seed: s.seed_of(&key),
                    metrics,
                    steps: None,
                };
                records.push((key, record));
            }
        }
    }
    let paired = PairedRuns::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
    let e = empirical_table(&s, &paired).unwrap();
    let chosen: Vec<(u32, bool)> = e.rows.iter().map(|r| (r.rho, r.within)).collect();
    assert_eq!(chosen, [(1, true), (2, false)]);
    assert_eq!(e.table.rows(), &[(5.0, 1), (100.0, 2)]);
    let c = &e.rows[1].candidates[1];
    assert_eq!((c.rho, c.sum_of_costs.mean), (2, Some(1.0)));
    // A tighter tolerance moves ω = 0 to ρ = 2.
    let strict = Study {
        tolerance: Tolerance {
            safety_waits: 0.5,
            sum_of_costs: 0.5,
        },
        ..s.clone()
    };
    assert_eq!(empirical_table(&strict, &paired).unwrap().rows[0].rho, 2);
}

#[test]
fn t_quantiles() {
    assert!((t_quantile_95(1) - 12.7062).abs() < 1e-4);
    assert!((t_quantile_95(30) - 2.0423).abs() < 1e-4);
    // df 49 (50 sims): 2.0096; df 120: 1.9799; large: 1.96.
    assert!((t_quantile_95(49) - 2.0096).abs() < 1e-3);
    assert!((t_quantile_95(120) - 1.9799).abs() < 1e-3);
    assert!((t_quantile_95(1_000_000) - 1.96).abs() < 1e-3);
    assert!(t_quantile_95(0).is_infinite());
}

#[test]
fn intervals() {
    let i = Interval::of(&[1.0, 2.0, 3.0]);
    assert_eq!(i.mean, Some(2.0));
    // s = 1, n = 3: 4.3027 / √3.
    let hw = i.half_width.unwrap();
    assert!((hw - 4.3027 / 3f64.sqrt()).abs() < 1e-9);
    assert!((i.low().unwrap() - (2.0 - hw)).abs() < 1e-12);
    let one = Interval::of(&[5.0]);
    assert_eq!(
        (one.mean, one.half_width, one.low()),
        (Some(5.0), None, None)
    );
    let none = Interval::of(&[]);
    assert_eq!((none.n, none.mean), (0, None));
    let flat = Interval::of(&[4.0; 10]);
    assert_eq!(flat.half_width, Some(0.0));
}

/// Shares at one rate from `sims` simulations that each predicted and realised, rank by
/// rank, what `pairs` says (so the bootstrap over the simulations has no spread).
fn shares_over(sims: usize, pairs: &[(u64, u64)]) -> RankShares {
    let runs: Vec<RunMetrics> = (0..sims)
        .map(|_| {
            let mut m = RunMetrics::default();
            for (i, &(p, r)) in pairs.iter().enumerate() {
                m.rank_predicted[i] = p;
                m.rank_realized[i] = r;
            }
            m
        })
        .collect();
    RankShares::of(1.0, &runs, 7)
}

fn shares(pairs: &[(u64, u64)]) -> RankShares {
    shares_over(10, pairs)
}

#[test]
fn derived_rule_needs_every_rank_up_to_rho() {
    // The largest r such that every rank j ≤ r has p_j ≥ θ (here each p_j is the same in
    // every simulation, so its lower bound is p_j itself).
    let s = shares(&[(10, 9), (10, 6), (10, 4), (10, 1)]);
    assert_eq!(derive_range(&s, 0.5), (2, DerivedBy::Threshold));
    assert_eq!(derive_range(&s, 0.4), (3, DerivedBy::Threshold));
    assert_eq!(
        derive_range(&s, 0.6),
        (2, DerivedBy::Threshold),
        "θ is inclusive"
    );
    // A far rank that comes true more often than a near one does not count: ρ = 2 would
    // resolve rank 1 too, which rarely comes true.
    let s = shares(&[(10, 4), (10, 6)]);
    assert_eq!(derive_range(&s, 0.5), (1, DerivedBy::Floor));
    assert_eq!(
        derive_range_first_rule(&s, 0.5),
        2,
        "the first rule looked at rank 2 alone"
    );
    let s = shares(&[(10, 9), (10, 4), (10, 6)]);
    assert_eq!(derive_range(&s, 0.5).0, 1);
    assert_eq!(derive_range_first_rule(&s, 0.5), 3);
    // No predictions at all: 5.
    assert_eq!(
        derive_range(&shares(&[]), 0.5),
        (5, DerivedBy::NoPredictions)
    );
    // Capped at 5 even when ranks 6–8 qualify.
    let s = shares(&[(1, 1); 8]);
    assert_eq!(derive_range(&s, 1.0), (5, DerivedBy::Threshold));
    // Ranks without predictions pass.
    let s = shares(&[(10, 10), (0, 0)]);
    assert_eq!(derive_range(&s, 0.5), (5, DerivedBy::Threshold));
}

#[test]
fn derived_rule_reads_the_lower_bound_over_simulations() {
    // p_1 = 0.6 pooled, but the simulations disagree (one realises all, one none): the
    // lower end of its interval is below θ = 0.5, so even rank 1 does not qualify.
    let runs: Vec<RunMetrics> = [(10, 10), (10, 2), (10, 0), (10, 10)]
        .iter()
        .map(|&(p, r)| {
            let mut m = RunMetrics::default();
            m.rank_predicted[0] = p;
            m.rank_realized[0] = r;
            m
        })
        .collect();
    let s = RankShares::of(1.0, &runs, 7);
    assert_eq!(s.share(1), Some(0.55));
    assert!(s.low(1).unwrap() < 0.5 && s.high(1).unwrap() > 0.55);
    assert_eq!(derive_range(&s, 0.5), (1, DerivedBy::Floor));
    assert_eq!(derive_range_first_rule(&s, 0.5), 1);
    // The same shares with no spread qualify.
    assert_eq!(
        derive_range(&shares(&[(10, 6)]), 0.5),
        (5, DerivedBy::Threshold)
    );
}

#[test]
fn derived_table_never_grows_with_omega() {
    // Stage-1 records whose shares rise again at a high rate: the derived ρ stays at the
    // lower value of the rate before (monotone).
    let s = Study {
        rates: vec![0.0, 5.0, 30.0],
        sims: 3,
        ..small()
    };
    let p_at = [(10, 9), (10, 2), (10, 9)];
    let mut records = Vec::new();
    for (rate, &(p, r)) in p_at.iter().enumerate() {
        for sim in 0..3 {
            let mut m = RunMetrics::default();
            for k in 0..RANKS {
                m.rank_predicted[k] = p;
                m.rank_realized[k] = r;
            }
            let key = RunKey {
                stage: Stage::Research,
                rate,
                policy: 0,
                motion: 0,
                sim,
            };
            let record = RunRecord {
                stage: 1,
                policy: None,
                motion: None,
                omega: s.rates[rate],
                sim,
                seed: s.seed_of(&key),
                metrics: m,
                steps: None,
            };
            records.push((key, record));
        }
    }
    let stage1 = Stage1::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
    let rhos: Vec<(u32, DerivedBy)> = stage1.derived.iter().map(|d| (d.rho, d.by)).collect();
    assert_eq!(
        rhos,
        [
            (5, DerivedBy::Threshold),
            (1, DerivedBy::Floor),
            (1, DerivedBy::Monotone)
        ]
    );
}

#[test]
fn derived_table_uses_midpoints_and_joins_rows() {
    let t = derived_table(&PAPER_RATES, &[5, 4, 4, 3, 3, 2, 2, 2, 1, 1, 1, 1, 1, 1]).unwrap();
    assert_eq!(
        t.rows(),
        &[(0.02, 5), (0.7, 4), (2.5, 3), (7.5, 2), (100.0, 1)],
        "Table II comes out as the paper's table"
    );
    for (&w, &rho) in PAPER_RATES
        .iter()
        .zip(&[5, 4, 4, 3, 3, 2, 2, 2, 1, 1, 1, 1, 1, 1])
    {
        assert_eq!(t.lookup(w), rho);
    }
    assert_eq!(derived_table(&[3.0], &[2]).unwrap().rows(), &[(100.0, 2)]);
    assert_eq!(
        derived_table(&[0.0, 10.0], &[1, 3]).unwrap().rows(),
        &[(5.0, 1), (100.0, 3)]
    );
    assert!(derived_table(&[], &[]).is_err());
}

#[test]
fn reductions() {
    let r = reduction(&[(10.0, 5.0), (30.0, 10.0)]);
    assert_eq!(r.ratio_of_totals, Some(40.0 / 15.0));
    assert_eq!(r.mean_of_ratios, Some(2.5));
    assert_eq!((r.rates, r.skipped), (2, 0));
    let r = reduction(&[(0.0, 0.0), (8.0, 4.0)]);
    assert_eq!(r.ratio_of_totals, Some(2.0));
    assert_eq!(r.mean_of_ratios, Some(2.0));
    assert_eq!(r.skipped, 1);
    let r = reduction(&[]);
    assert_eq!((r.ratio_of_totals, r.mean_of_ratios), (None, None));
    assert!(Band::Low.contains(4.0) && !Band::Low.contains(5.0) && Band::High.contains(5.0));
}

#[test]
fn repeat_threshold_is_from_which_on() {
    let l = |omega, mean| RepeatLevel {
        omega,
        mean,
        peak: mean,
    };
    let levels = [
        l(0.0, 3.0),
        l(1.0, 0.5),
        l(5.0, 1.2),
        l(10.0, 0.8),
        l(20.0, 0.1),
    ];
    assert_eq!(repeat_threshold(&levels, |l| l.mean), Some(10.0));
    assert_eq!(repeat_threshold(&levels[..3], |l| l.mean), None);
    assert_eq!(repeat_threshold(&[l(0.0, 0.2)], |l| l.mean), Some(0.0));
}

#[test]
fn validation_names_the_setting() {
    let key = |s: Study| match s.validate() {
        Err(StudyError::Setting { key, .. }) => key,
        other => panic!("{other:?}"),
    };
    assert!(small().validate().is_ok());
    assert_eq!(key(Study { sims: 0, ..small() }), "sims");
    assert_eq!(
        key(Study {
            rates: vec![],
            ..small()
        }),
        "rates"
    );
    assert_eq!(
        key(Study {
            rates: vec![5.0, 1.0],
            ..small()
        }),
        "rates"
    );
    assert_eq!(
        key(Study {
            rates: vec![-1.0],
            ..small()
        }),
        "rates"
    );
    assert_eq!(
        key(Study {
            rates: vec![101.0],
            ..small()
        }),
        "rates"
    );
    assert_eq!(
        key(Study {
            theta: 0.0,
            ..small()
        }),
        "theta"
    );
    assert_eq!(
        key(Study {
            theta: 1.5,
            ..small()
        }),
        "theta"
    );
    assert_eq!(
        key(Study {
            robots: 0,
            ..small()
        }),
        "robots"
    );
    let derived = StudyPolicy::of(PolicyKind::AdaptiveDerived);
    let twice = vec![derived, derived];
    assert_eq!(
        key(Study {
            policies: twice,
            ..small()
        }),
        "policies"
    );
}

#[test]
fn records_round_trip_and_aggregate() {
    let s = Study { sims: 3, ..small() };
    let mut records: Vec<(RunKey, RunRecord)> = Vec::new();
    let mut tables = Tables::default();
    // In the order the command runs them: stage 1; stage 2 but the empirical table's
    // runs, which need the fixed ranges' runs first.
    let (later, first): (Vec<RunKey>, Vec<RunKey>) = s
        .runs()
        .into_iter()
        .partition(|k| s.needs_empirical_table(k));
    for key in first.into_iter().chain(later) {
        if key.stage == Stage::Algorithm && tables.derived.is_none() {
            let stage1 = Stage1::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
            tables.derived = Some(stage1.table);
        }
        if s.needs_derived_table(&key) {
            assert!(matches!(
                s.simulate(&key, &Tables::default()),
                Err(SimulateError::Study(StudyError::NoDerivedTable))
            ));
        }
        if s.needs_empirical_table(&key) {
            assert!(
                matches!(
                    s.simulate(&key, &tables),
                    Err(SimulateError::Study(StudyError::NoEmpiricalTable))
                ) || tables.empirical.is_some()
            );
            if tables.empirical.is_none() {
                let paired = PairedRuns::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
                tables.empirical = Some(empirical_table(&s, &paired).unwrap().table);
            }
        }
        let (record, _) = s.simulate(&key, &tables).unwrap();
        let text = serde_json::to_string(&record).unwrap();
        let back: RunRecord = serde_json::from_str(&text).unwrap();
        assert_eq!(s.key_of(&back).unwrap(), key);
        if key.stage == Stage::Algorithm {
            assert_eq!(back.metrics.executed_collisions, 0);
            assert_eq!(back.metrics.overdrawn, 0, "the rule both never overdraws");
        }
        records.push((key, back));
    }
    records.sort_by_key(|(k, _)| *k);
    let stage1 = Stage1::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
    assert_eq!(stage1.steps.len(), 3 * 25);
    assert_eq!(stage1.derived.len(), 3);
    assert!(stage1.derived.iter().all(|d| (1..=5).contains(&d.rho)));
    let rows = Stage2Row::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
    assert_eq!(rows.len(), 3 * s.policies.len());
    // The aggregate is the mean of the records.
    let (k0, _) = records
        .iter()
        .find(|(k, _)| k.stage == Stage::Algorithm)
        .unwrap();
    let cs: Vec<f64> = records
        .iter()
        .filter(|(k, _)| k.stage == Stage::Algorithm && k.rate == k0.rate && k.policy == k0.policy)
        .map(|(_, r)| r.metrics.cs as f64)
        .collect();
    let row = rows
        .iter()
        .find(|r| r.rate == k0.rate && r.policy == k0.policy)
        .unwrap();
    assert_eq!(row.cs.mean, Some(cs.iter().sum::<f64>() / 3.0));
    // none against itself is 1 wherever it calls at all.
    let none = s.baseline().unwrap();
    let r = policy_reduction(&s, &rows, none, "cs", Band::All).unwrap();
    if let Some(x) = r.ratio_of_totals {
        assert!((x - 1.0).abs() < 1e-12);
    }
    // A record of another study is refused.
    let mut foreign = records[0].1.clone();
    foreign.seed ^= 1;
    assert!(s.key_of(&foreign).is_err());
    foreign = records[0].1.clone();
    foreign.omega = 7.0;
    assert!(s.key_of(&foreign).is_err());
}

/// A 16×16 map with a wall line and a scenario of `rows` distinct rows (row i: start
/// (i, 0), goal (15 − i, 15)).
fn map_data(rows: u32) -> MapData {
    let mut grid = Grid::new(16, 16).unwrap();
    for x in 2..14 {
        grid.set_blocked(8 * 16 + x, true);
    }
    let pairs = (0..rows)
        .map(|i| (Position::new(i, 0), Position::new(15 - i, 15)))
        .collect();
    MapData {
        grid,
        pairs: Some(pairs),
    }
}

#[test]
fn scenario_rows_are_blocks_per_simulation_or_the_first_rows() {
    let rows = |how: ScenRows, sim| how.rows(sim, 3, 7).collect::<Vec<_>>();
    assert_eq!(rows(ScenRows::Blocks, 0), [0, 1, 2]);
    assert_eq!(rows(ScenRows::Blocks, 1), [3, 4, 5]);
    assert_eq!(
        rows(ScenRows::Blocks, 2),
        [6, 0, 1],
        "wraps around the file"
    );
    assert_eq!(rows(ScenRows::First, 2), [0, 1, 2]);
}

#[test]
fn a_study_on_a_given_map_runs_there_and_keeps_its_rows_per_simulation() {
    let map = StudyMap::new(
        "m.map".into(),
        Some("m.scen".into()),
        None,
        50.0,
        map_data(10),
    );
    assert_eq!(map.scen_rows, Some(ScenRows::Blocks));
    assert_eq!(map.obstacles, 12);
    let s = Study {
        robots: 4,
        ..small()
    }
    .on_map(map.clone());
    assert_eq!((s.width, s.height), (16, 16));
    assert!((s.obstacle_share - 1200.0 / 256.0).abs() < 1e-12);
    s.validate().unwrap();
    let runs = s.runs();
    let key = runs[1]; // stage 1, first rate, sim 1: rows 4…7
    let config = s.config(&key, &Tables::default()).unwrap();
    assert_eq!(config.environment.dynamic_share, 50.0);
    let scenario = s.scenario(&key, &config).unwrap();
    assert_eq!(scenario.grid, map.data.as_ref().unwrap().grid);
    assert_eq!(scenario.dynamic.len(), 6, "half of the 12 obstacles");
    assert_eq!(scenario.starts, [4, 5, 6, 7]);
    let (record, _) = s
        .simulate(&runs[runs.len() - 1], &Tables::default())
        .unwrap();
    assert_eq!(record.metrics.executed_collisions, 0);
    assert_eq!(s.key_of(&record).unwrap(), runs[runs.len() - 1]);
    // Too many robots for the scenario's rows.
    let e = Study {
        robots: 11,
        ..s.clone()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("only 10 rows"), "{e}");
}

#[test]
fn a_study_map_is_compared_by_contents_and_reattached_only_to_the_same_map() {
    let plain_map = || MapData {
        pairs: None,
        ..map_data(0)
    };
    let map = StudyMap::new("a/m.map".into(), None, None, 10.0, plain_map());
    let s = small().on_map(map);
    let json = serde_json::to_string(&s).unwrap();
    assert!(
        !json.contains("data"),
        "the contents stay out of study.json"
    );
    let mut back: Study = serde_json::from_str(&json).unwrap();
    assert!(back.same_as(&s));
    let key = back.runs()[0];
    let config = back.config(&key, &Tables::default()).unwrap();
    assert!(matches!(
        back.scenario(&key, &config),
        Err(SimulateError::Study(StudyError::MapNotLoaded(_)))
    ));
    let mut other = plain_map();
    other.grid.set_blocked(0, true);
    let slot = back.map.as_mut().unwrap();
    assert!(matches!(
        slot.attach(other),
        Err(StudyError::MapMismatch { .. })
    ));
    slot.attach(plain_map()).unwrap();
    slot.file = "elsewhere/m.map".into();
    assert!(back.same_as(&s), "the path does not matter");
    back.scenario(&key, &config).unwrap();
    let mut shares = back.clone();
    shares.map.as_mut().unwrap().dynamic_share = 20.0;
    assert!(!shares.same_as(&s));
    assert!(!small().same_as(&s));
    // The paper's study has no map key at all.
    let plain = serde_json::to_value(Study::default()).unwrap();
    assert!(plain.get("map").is_none());
}

#[test]
fn a_motion_comparison_runs_each_policy_under_each_layer_with_one_seed() {
    use crate::motion::Motion;
    let s = Study {
        rates: vec![5.0],
        policies: vec!["none".parse().unwrap(), "fixed:1".parse().unwrap()],
        motions: vec![Motion::Hold, Motion::Pibt],
        ..small()
    };
    s.validate().unwrap();
    let runs = s.runs();
    let stage2: Vec<&RunKey> = runs
        .iter()
        .filter(|k| k.stage == Stage::Algorithm)
        .collect();
    // Canonical order: policy, then layer, then sim.
    let order: Vec<(usize, usize, u32)> =
        stage2.iter().map(|k| (k.policy, k.motion, k.sim)).collect();
    assert_eq!(
        order,
        [
            (0, 0, 0),
            (0, 0, 1),
            (0, 1, 0),
            (0, 1, 1),
            (1, 0, 0),
            (1, 0, 1),
            (1, 1, 0),
            (1, 1, 1)
        ]
    );
    let tables = Tables::default();
    for k in &stage2 {
        let config = s.config(k, &tables).unwrap();
        assert_eq!(config.motion.kind(), s.layers()[k.motion]);
        // Paired: the seed is the simulation's, whatever the layer.
        assert_eq!(config.scenario.seed, run_seed(s.seed, k.sim));
    }
    assert_eq!(
        s.config(&runs[0], &tables).unwrap().motion.kind(),
        Motion::Hold
    );
    // A record names its layer and comes back to its key; the other layer's is another run.
    let pibt = stage2[2];
    let (record, _) = s.simulate(pibt, &tables).unwrap();
    assert_eq!(record.motion, Some(Motion::Pibt));
    assert_eq!(s.key_of(&record).unwrap(), *pibt);
    let (stage1, _) = s.simulate(&runs[0], &tables).unwrap();
    assert_eq!(stage1.motion, None);
    let unnamed = RunRecord {
        motion: None,
        ..record.clone()
    };
    assert!(s.key_of(&unnamed).is_err(), "a compared layer is named");
    // A study of one layer neither names it nor accepts a record that does.
    let single = Study {
        motions: Vec::new(),
        ..s.clone()
    };
    assert!(single.key_of(&record).is_err());
    assert_eq!(single.key_of(&unnamed).unwrap().motion, 0);
    assert!(!single.same_as(&s));
    let text = serde_json::to_string(&single).unwrap();
    assert!(!text.contains("motions"), "{text}");
}

#[test]
fn a_setting_is_moot_for_a_study_only_where_it_is_moot_at_every_rate() {
    let keys = |s: &Study| -> Vec<&'static str> { s.moot().iter().map(|m| m.key).collect() };
    let calm = Study {
        rates: vec![0.0],
        ..small()
    };
    assert!(keys(&calm).contains(&"keep_connected"));
    assert!(keys(&calm).contains(&"communication"), "global visibility");
    let swept = Study {
        rates: vec![0.0, 5.0],
        ..small()
    };
    assert!(
        !keys(&swept).contains(&"keep_connected"),
        "ω = 5 % reads it"
    );
    let limited = Study {
        visibility: crate::belief::Radius::Cells(4.0),
        ..swept
    };
    assert!(!keys(&limited).contains(&"communication"));
}
