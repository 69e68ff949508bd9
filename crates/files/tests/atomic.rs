//! Atomic writes: no temporary is left behind, stale ones are cleared.

#[test]
fn atomic_writes_leave_no_temporary_behind_and_clear_stale_ones() {
    let dir = std::env::temp_dir().join(format!("pbbot-atomic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let target = dir.join("model.safetensors");
    // What a killed writer (a process that no longer exists) left behind, and a stranger's file.
    let stale = dir.join(".model.safetensors.4294967.tmp");
    let other = dir.join(".other.safetensors.4294967.tmp");
    std::fs::write(&stale, b"half").unwrap();
    std::fs::write(&other, b"not ours").unwrap();
    files::atomic_write(&target, b"whole").unwrap();
    assert_eq!(std::fs::read(&target).unwrap(), b"whole");
    assert!(
        !stale.exists(),
        "a stale temporary of this target is removed"
    );
    assert!(
        other.exists(),
        "another target's temporaries are left alone"
    );
    // A folder at the target is refused, and no temporary of it is left behind.
    let blocked = dir.join("blocked");
    std::fs::create_dir_all(blocked.join("inside")).unwrap();
    assert!(files::atomic_write(&blocked, b"x").is_err());
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".blocked."))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn links_keep_their_targets_and_streams_are_written_in_place() {
    use std::os::unix::fs::FileTypeExt;
    let dir = std::env::temp_dir().join(format!("pbbot-inplace-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A link to a results file: the file is replaced, the link stays a link.
    let real = dir.join("run-7.json");
    let link = dir.join("latest.json");
    std::fs::write(&real, b"old").unwrap();
    std::os::unix::fs::symlink(&real, &link).unwrap();
    files::atomic_write(&link, b"new").unwrap();
    assert!(link.is_symlink());
    assert_eq!(std::fs::read(&real).unwrap(), b"new");
    // A FIFO (as `/dev/stdout` is when piped): the reader gets the bytes, the FIFO stays one.
    let fifo = dir.join("pipe");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(&fifo).unwrap())
        };
        files::atomic_write(&fifo, b"streamed").unwrap();
        assert_eq!(reader.join().unwrap(), b"streamed");
        assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    }
    // /dev/null takes the bytes and stays a device.
    files::atomic_write(std::path::Path::new("/dev/null"), b"gone").unwrap();
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_path_that_cannot_be_written_is_found_before_the_work() {
    let dir = std::env::temp_dir().join(format!("pbbot-writable-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A new file, in a folder that exists or will be made, is writable; the probe is gone.
    files::check_writable(&dir.join("model.safetensors")).unwrap();
    files::check_writable(&dir.join("new/folder/run.json")).unwrap();
    assert!(dir.join("new/folder").is_dir());
    let left = std::fs::read_dir(&dir).unwrap().flatten().count();
    assert_eq!(left, 1, "only the made folder is left");
    // A file in place of a folder, a folder in place of the file: errors, as the write's.
    std::fs::write(dir.join("plain"), b"x").unwrap();
    assert!(files::check_writable(&dir.join("plain/inside.json")).is_err());
    assert!(files::check_writable(&dir.join("new")).is_err());
    assert!(files::check_writable(std::path::Path::new("/dev/null/x")).is_err());
    // A device is appended to, so it only has to open.
    files::check_writable(std::path::Path::new("/dev/null")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_link_to_a_folder_is_refused_and_a_dangling_link_makes_its_file() {
    let dir = std::env::temp_dir().join(format!("pbbot-links-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    // A rename over a link to a folder would replace the link with the file.
    let to_folder = dir.join("latest.json");
    std::os::unix::fs::symlink("runs", &to_folder).unwrap();
    let err = files::atomic_write(&to_folder, b"x").unwrap_err();
    assert_eq!(err.kind(), std::io::ErrorKind::IsADirectory, "{err}");
    assert!(files::check_writable(&to_folder).is_err());
    assert!(to_folder.is_symlink() && dir.join("runs").is_dir());
    // A link to a file not made yet: the write makes that file, and the link stays.
    let dangling = dir.join("next.json");
    std::os::unix::fs::symlink("runs/7.json", &dangling).unwrap();
    files::check_writable(&dangling).unwrap();
    files::atomic_write(&dangling, b"seven").unwrap();
    assert!(dangling.is_symlink());
    assert_eq!(std::fs::read(dir.join("runs/7.json")).unwrap(), b"seven");
    // A link to a dangling link would have its middle link replaced: refused, both stay.
    let chain = dir.join("chain.json");
    std::os::unix::fs::symlink("gone.json", dir.join("middle.json")).unwrap();
    std::os::unix::fs::symlink("middle.json", &chain).unwrap();
    assert!(files::atomic_write(&chain, b"x").is_err());
    assert!(files::check_writable(&chain).is_err());
    assert!(dir.join("middle.json").is_symlink() && !dir.join("gone.json").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_check_agrees_with_the_write_on_every_kind_of_path() {
    let dir = std::env::temp_dir().join(format!("pbbot-agree-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("folder")).unwrap();
    std::fs::write(dir.join("file"), b"old").unwrap();
    let link = |name: &str, to: &str| std::os::unix::fs::symlink(to, dir.join(name)).unwrap();
    link("to-file", "file");
    link("to-folder", "folder");
    link("dangling", "made-by-link");
    link("loop-a", "loop-b");
    link("loop-b", "loop-a");
    link("to-null", "/dev/null");
    let paths = [
        "missing",
        "new/folder/run.json",
        "file",
        "file/inside",
        "folder",
        "to-file",
        "to-folder",
        "dangling",
        "loop-a",
        "to-null",
    ];
    for name in paths {
        let path = dir.join(name);
        let checked = files::check_writable(&path);
        let written = files::atomic_write(&path, b"new");
        assert_eq!(
            checked.is_ok(),
            written.is_ok(),
            "{name}: check {checked:?}, write {written:?}"
        );
    }
    assert_eq!(std::fs::read(dir.join("file")).unwrap(), b"new");
    assert!(dir.join("to-file").is_symlink() && dir.join("to-folder").is_symlink());
    std::fs::remove_dir_all(&dir).unwrap();
}
