//! What a sensor's direct light costs as the luminaires multiply: generated floors of 4 × 4,
//! 10 × 10 and 20 × 20 rooms with ten luminaires each (160, 1 000 and 4 000 lights), the
//! direct illuminance at 64 receivers on the work plane and the walls. A shadow ray per
//! light would make the time per sensor grow as the lights; the lightcut's grows as the
//! lights near enough to matter, which a floor's walls and distances bound.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use jnd_lighting::Sensor;
use jnd_lighting::sensors::direct_illuminance;
use jnd_scene::generated::{floor_of_rooms, receivers};

fn sensor_direct(c: &mut Criterion) {
    let mut group = c.benchmark_group("sensor_direct");
    group.sample_size(10).measurement_time(Duration::from_secs(3));
    for side in [4, 10, 20] {
        let scene = floor_of_rooms(side, 10);
        let sensors: Vec<Sensor> =
            receivers(&scene, 64).into_iter().map(|(position, normal)| Sensor { position, normal }).collect();
        group.throughput(Throughput::Elements(sensors.len() as u64));
        group.bench_with_input(BenchmarkId::new("lights", scene.lights().len()), &sensors, |b, sensors| {
            b.iter(|| sensors.iter().map(|s| direct_illuminance(&scene, s, 16)[1]).sum::<f32>())
        });
    }
    group.finish();
}

criterion_group!(benches, sensor_direct);
criterion_main!(benches);
