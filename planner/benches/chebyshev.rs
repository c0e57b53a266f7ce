//! Chebyshev QP solve times: the two paper stances with both backends, and throughput over 2000
//! perturbed stances as a planner would feed them (cold, and warm-started from the previous
//! stance's active set).

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use planner::balance::{BalanceResult, ChebyshevQp, ChebyshevSettings};
use planner::qp::{ActiveSetSolver, ClarabelSolver, QpSolver};
use planner::stance::{parse_stance_json, perturb, PerturbationRanges, SplitMix64, Stance};

fn stance(name: &str) -> Stance {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/stances")
        .join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).expect("stance file");
    parse_stance_json(&text, &path).expect("valid stance").1
}

fn paper_stances(c: &mut Criterion) {
    let mut group = c.benchmark_group("chebyshev_solve");
    for name in ["paper-cowiping", "paper-four-fixed"] {
        let s = stance(name);
        let mut qp = ChebyshevQp::new(ChebyshevSettings::default()).unwrap();
        let mut out = BalanceResult::default();
        let mut active = ActiveSetSolver::default();
        group.bench_function(BenchmarkId::new("active_set_cold", name), |b| {
            b.iter(|| {
                qp.solve_into(black_box(&s), &mut active, None, &mut out);
                black_box(out.radius())
            })
        });
        qp.solve_into(&s, &mut active, None, &mut out);
        let warm = out.active_set.clone();
        group.bench_function(BenchmarkId::new("active_set_warm", name), |b| {
            b.iter(|| {
                qp.solve_into(black_box(&s), &mut active, Some(&warm), &mut out);
                black_box(out.radius())
            })
        });
        group.bench_function(BenchmarkId::new("build_rows_only", name), |b| {
            b.iter(|| {
                qp.build(black_box(&s));
                black_box(qp.problem().ineq.len())
            })
        });
        let mut clarabel = ClarabelSolver::default();
        group.bench_function(BenchmarkId::new("clarabel", name), |b| {
            b.iter(|| {
                qp.solve_into(black_box(&s), &mut clarabel, None, &mut out);
                black_box(out.radius())
            })
        });
    }
    group.finish();
}

fn perturbed_stances(n: usize) -> Vec<Stance> {
    let mut rng = SplitMix64::new(42);
    let bases = [stance("paper-cowiping"), stance("paper-four-fixed")];
    // A planner's neighbouring candidates: small moves of the contacts and the CoM target.
    let ranges = PerturbationRanges {
        position_m: 0.01,
        rotation_rad: 0.02,
        friction_factor: 0.05,
        com_m: 0.01,
        sliding_turn_rad: 0.1,
    };
    (0..n)
        .map(|k| perturb(&bases[k / (n / 2)], &ranges, &mut rng))
        .collect()
}

fn throughput(c: &mut Criterion) {
    let stances = perturbed_stances(2000);
    let mut group = c.benchmark_group("chebyshev_throughput_2000");
    group.throughput(Throughput::Elements(stances.len() as u64));
    group.sample_size(20);
    let mut qp = ChebyshevQp::new(ChebyshevSettings::default()).unwrap();
    let mut out = BalanceResult::default();
    let mut active = ActiveSetSolver::default();
    group.bench_function("active_set_cold", |b| {
        b.iter(|| {
            for s in &stances {
                qp.solve_into(s, &mut active, None, &mut out);
                black_box(out.radius());
            }
        })
    });
    group.bench_function("active_set_warm", |b| {
        let mut previous: Vec<usize> = Vec::new();
        b.iter(|| {
            for s in &stances {
                qp.solve_into(s, &mut active, Some(&previous), &mut out);
                previous.clear();
                previous.extend_from_slice(&out.active_set);
                black_box(out.radius());
            }
        })
    });
    group.finish();
    // Clarabel is ~100× slower: time the first 200 stances only.
    let mut group = c.benchmark_group("chebyshev_throughput_200");
    group.throughput(Throughput::Elements(200));
    group.sample_size(10);
    let mut clarabel = ClarabelSolver::default();
    group.bench_function("clarabel", |b| {
        b.iter(|| {
            for s in &stances[..200] {
                qp.solve_into(s, &mut clarabel as &mut dyn QpSolver, None, &mut out);
                black_box(out.radius());
            }
        })
    });
    group.finish();
}

criterion_group!(benches, paper_stances, throughput);
criterion_main!(benches);
