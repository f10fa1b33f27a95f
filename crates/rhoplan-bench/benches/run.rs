//! Criterion benchmark: one whole run of the paper's scenario (Table I: 50×50, 20 robots,
//! α = 25 %, 150 steps, adaptive policy) at ω = 5 % and ω = 60 %.
//!
//! `cargo bench -p rhoplan-bench --bench run`
use criterion::{black_box, Criterion};
use rhoplan::config::Settings;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;

fn paper_run(c: &mut Criterion) {
    let mut group = c.benchmark_group("paper_scenario_run");
    for omega in [5.0, 60.0] {
        let config = Settings {
            change_rate: omega,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let scenario = Scenario::generate(&config).expect("the paper's scenario");
        group.bench_function(format!("omega_{omega}"), |b| {
            b.iter(|| {
                let sim = Simulation::new(&config, scenario.clone()).expect("valid");
                black_box(sim.run().metrics.cs)
            })
        });
    }
    group.finish();
}

// `criterion_group!` would generate an undocumented public function; the same by hand.
fn main() {
    let mut c = Criterion::default().sample_size(20).configure_from_args();
    paper_run(&mut c);
    c.final_summary();
}
