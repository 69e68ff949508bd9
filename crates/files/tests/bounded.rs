//! Bounded reads of the files a user names: whole files within the bound, an error past it,
//! and no hang on a stream that never ends.

use std::io::ErrorKind;
use std::path::Path;

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pbbot-bounded-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn a_file_within_the_bound_is_read_whole_and_one_past_it_is_refused() {
    let path = scratch("rules.toml");
    std::fs::write(&path, b"gravity = 1.2\n").unwrap();
    assert_eq!(files::read_bounded(&path, 14).unwrap(), b"gravity = 1.2\n");
    assert_eq!(
        files::read_bounded_text(&path, 100).unwrap(),
        "gravity = 1.2\n"
    );
    let error = files::read_bounded(&path, 13).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::FileTooLarge);
    assert_eq!(
        error.to_string(),
        "larger than 13 bytes, the most this input may be"
    );
    assert_eq!(
        files::read_bounded(&path, 0).unwrap_err().kind(),
        ErrorKind::FileTooLarge
    );
}

#[test]
fn a_stream_that_never_ends_is_an_error_once_past_the_bound() {
    // /dev/zero has no size to check first: the bound on what is read stops it.
    let error = files::read_bounded(std::path::Path::new("/dev/zero"), 1 << 20).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::FileTooLarge);
    assert_eq!(
        error.to_string(),
        "larger than 1 MiB, the most this input may be"
    );
    // An empty device reads as an empty file.
    assert!(
        files::read_bounded(std::path::Path::new("/dev/null"), 10)
            .unwrap()
            .is_empty()
    );
}

#[test]
fn text_that_is_not_utf8_a_folder_and_a_missing_file_are_errors() {
    let path = scratch("binary.toml");
    std::fs::write(&path, [0xff, 0xfe, 0x00]).unwrap();
    assert_eq!(
        files::read_bounded_text(&path, 100).unwrap_err().kind(),
        ErrorKind::InvalidData
    );
    let folder = std::env::temp_dir();
    assert_eq!(
        files::read_bounded(&folder, 100).unwrap_err().kind(),
        ErrorKind::IsADirectory
    );
    assert_eq!(
        files::read_bounded(&scratch("missing.toml"), 100)
            .unwrap_err()
            .kind(),
        ErrorKind::NotFound
    );
}

#[test]
fn an_existing_file_is_read_a_missing_one_is_none_and_a_bad_one_an_error() {
    let path = scratch("curve.csv");
    std::fs::write(&path, "frames,score\n10,1\n").unwrap();
    assert_eq!(
        files::read_existing_text(&path, 100).unwrap().as_deref(),
        Some("frames,score\n10,1\n")
    );
    assert_eq!(
        files::read_existing_text(&scratch("no-curve.csv"), 100).unwrap(),
        None
    );
    // A resumed run must not write a fresh file over one it could not read.
    let err = files::read_existing_text(Path::new("/dev/zero"), 100).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::FileTooLarge);
    std::fs::write(&path, [0xff, 0xfe]).unwrap();
    let err = files::read_existing_text(&path, 100).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::InvalidData);
}
