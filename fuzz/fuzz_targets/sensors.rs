//! The sensor CSV of `jnd lux`, read and written back by the command's own module.
#![no_main]

#[allow(dead_code)]
#[path = "../../crates/jnd-cli/src/sensor_table.rs"]
mod sensor_table;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(table) = sensor_table::SensorTable::read(data) {
        let readings = vec![jnd_lighting::Reading::default(); table.sensors.len()];
        let written = table.write_readings(&readings);
        // What jnd writes, jnd reads back: the same sensors.
        let again = sensor_table::SensorTable::read(written.as_slice()).expect("jnd reads its own output");
        assert_eq!(again.sensors.len(), table.sensors.len());
    }
});
