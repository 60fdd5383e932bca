//! Fuzz target: every registered format (its reader, through the registry's dispatch) on
//! arbitrary bytes; the first byte picks the format, the rest is the file.
#![no_main]
use ingest::formats::registry::FORMATS;
use ingest::formats::{read_recording, Purpose, ReadOptions};
use ingest::{IngestSettings, MarkerUse};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, body)) = data.split_first() else {
        return;
    };
    let format = FORMATS[pick as usize % FORMATS.len()];
    let ext = format.extensions()[0];
    let path = Path::new("fuzz").with_extension(ext.trim_start_matches('.'));
    let Ok(files) = format.manifest_files(None, vec![path.to_path_buf()]) else {
        return;
    };
    let settings = IngestSettings {
        force_rate_hz: Some(1000.0),
        ..IngestSettings::default()
    };
    let body = body.to_vec();
    let contents = move |_: &Path| Ok(body.clone());
    for purpose in [Purpose::Analysis, Purpose::Description] {
        let _ = read_recording(
            &files,
            &ReadOptions {
                settings: &settings,
                markers: MarkerUse::Use,
                contents: Some(&contents),
                purpose,
                spent_words: Default::default(),
            },
        );
    }
});
