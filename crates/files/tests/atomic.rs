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
    // A failed write (the target is a directory) removes its own temporary.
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
