//! Cost of one truth state and of one 100 Hz increment per scenario.

use abins_trajectory::{Scenario, Trajectory};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for &name in Scenario::names() {
        let scenario = Scenario::named(name).expect("built-in");
        let traj = Trajectory::try_new(&scenario).expect("valid defaults");
        c.bench_function(&format!("state_at/{name}"), |b| b.iter(|| traj.state_at(black_box(1.234))));
        c.bench_function(&format!("increment_100hz/{name}"), |b| {
            b.iter(|| traj.increment(black_box(1.23), black_box(1.24)))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
