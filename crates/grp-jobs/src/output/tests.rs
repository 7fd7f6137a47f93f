use super::*;

fn read(p: &Path) -> String {
    fs::read_to_string(p).unwrap()
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_file_that_appears_is_never_replaced_and_the_result_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval.json");
    check_absent(&out, false).unwrap();
    fs::write(&out, "the user's").unwrap();
    let e = write_file(&out, b"new", false).unwrap_err();
    let OutputError::Appeared { kept, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!(read(&out), "the user's");
    assert_eq!(read(kept), "new");
    assert!(e.to_string().contains(&kept.display().to_string()), "{e}");
    assert_eq!(names(dir.path()).len(), 2, "{:?}", names(dir.path()));
}

#[test]
fn a_directory_that_appears_is_never_replaced_and_the_result_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let staging = StagingDir::new(&out, false).unwrap();
    fs::write(staging.path("model.json"), "new").unwrap();
    fs::create_dir(&out).unwrap();
    fs::write(out.join("mine.txt"), "the user's").unwrap();
    let e = staging.commit().unwrap_err();
    let OutputError::Appeared { kept, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!(read(&out.join("mine.txt")), "the user's");
    assert_eq!(read(&kept.join("model.json")), "new");
    assert!(!kept.file_name().unwrap().to_string_lossy().starts_with('.'));
}

#[test]
fn the_portable_fallbacks_never_replace_either() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    fs::write(&a, "a").unwrap();
    fs::write(&b, "b").unwrap();
    let e = rename_noreplace_portable(&a, &b, Kind::File).unwrap_err();
    assert_eq!(e.kind(), io::ErrorKind::AlreadyExists);
    assert_eq!((read(&a), read(&b)), ("a".into(), "b".into()));
    let (c, d) = (dir.path().join("c"), dir.path().join("d"));
    fs::create_dir(&c).unwrap();
    fs::create_dir(&d).unwrap();
    fs::write(d.join("x"), "x").unwrap();
    let e = rename_noreplace_portable(&c, &d, Kind::Dir).unwrap_err();
    assert_eq!(e.kind(), io::ErrorKind::AlreadyExists);
    assert_eq!(read(&d.join("x")), "x");
    fs::remove_dir_all(&d).unwrap();
    rename_noreplace_portable(&c, &d, Kind::Dir).unwrap();
    assert!(d.is_dir() && !c.exists());
}

#[test]
fn forced_replaces_a_directory_as_a_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    fs::create_dir(&out).unwrap();
    fs::write(out.join("old.txt"), "old").unwrap();
    let staging = StagingDir::new(&out, true).unwrap();
    fs::write(staging.path("new.txt"), "new").unwrap();
    staging.commit().unwrap();
    assert_eq!(names(&out), ["new.txt"]);
    assert_eq!(names(dir.path()), ["run"]);
}

#[test]
fn a_failed_forced_move_puts_the_old_directory_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    fs::create_dir(&out).unwrap();
    fs::write(out.join("old.txt"), "old").unwrap();
    // The staged directory is gone: moving it in fails after the old one was moved aside.
    let e = replace_by_moving_aside(&dir.path().join("missing"), &out).unwrap_err();
    assert_eq!(e.kind(), io::ErrorKind::NotFound);
    assert_eq!(read(&out.join("old.txt")), "old");
    assert_eq!(names(dir.path()), ["run"]);
    // Through `publish` the same holds whichever way the directory is replaced.
    let e = publish(&dir.path().join("missing"), &out, true, Kind::Dir).unwrap_err();
    assert!(matches!(e, OutputError::MoveFailed { .. }), "{e}");
    assert_eq!(read(&out.join("old.txt")), "old");
}

#[cfg(unix)]
#[test]
fn forced_refuses_a_socket_a_link_or_the_wrong_kind() {
    let dir = tempfile::tempdir().unwrap();
    let sock = dir.path().join("s");
    let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    let e = write_file(&sock, b"x", true).unwrap_err();
    assert!(e.to_string().contains("is a socket"), "{e}");
    assert!(what_is(&sock).unwrap().is_some());
    let e = StagingDir::new(&sock, true).unwrap_err();
    assert!(e.to_string().contains("not a directory"), "{e}");
    let file = dir.path().join("f");
    fs::write(&file, "f").unwrap();
    let link = dir.path().join("l");
    std::os::unix::fs::symlink(&file, &link).unwrap();
    let e = check_absent(&link, true).unwrap_err();
    assert!(e.to_string().contains("symbolic link"), "{e}");
    let e = StagingDir::new(&file, true).unwrap_err();
    assert!(
        e.to_string().contains("a regular file, not a directory"),
        "{e}"
    );
    // What is refused is left alone, and no temporary file stays behind.
    assert_eq!(read(&file), "f");
    assert_eq!(names(dir.path()), ["f", "l", "s"]);
}

#[cfg(unix)]
#[test]
fn the_same_file_under_different_names_is_recognised() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = (dir.path().join("x.mcap"), dir.path().join("y.mcap"));
    let dotted = dir.path().join(".").join("x.mcap");
    let up = dir.path().join("sub").join("..").join("x.mcap");
    fs::create_dir(dir.path().join("sub")).unwrap();
    // Neither exists yet (two outputs), then both (an input and an output).
    assert!(same_file(&x, &dotted) && same_file(&x, &up));
    assert!(!same_file(&x, &y));
    fs::write(&x, "x").unwrap();
    let link = dir.path().join("l");
    std::os::unix::fs::symlink(&x, &link).unwrap();
    fs::hard_link(&x, &y).unwrap();
    assert!(same_file(&x, &link) && same_file(&x, &y) && same_file(&dotted, &y));
    assert!(!same_file(&x, &dir.path().join("other")));
}

#[test]
fn stale_staging_of_dead_runs_is_removed_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    // PIDs above Linux's maximum (2²²) never belong to a live process.
    let dead = 999_999_999u32;
    let me = std::process::id();
    fs::create_dir(dir.path().join(format!(".run.tmp-{dead}"))).unwrap();
    fs::write(dir.path().join(format!(".run.tmp-{dead}/model.json")), "x").unwrap();
    fs::write(dir.path().join(format!("run.tmp-{dead}")), "x").unwrap();
    for keep in [
        format!(".run.tmp-{me}"),
        format!("run.kept-{dead}"),
        format!(".run.old-{dead}"),
        format!(".runs.tmp-{dead}"),
        ".run.tmp-12x".to_string(),
        "run".to_string(),
    ] {
        fs::write(dir.path().join(keep), "keep").unwrap();
    }
    let removed = clean_stale(&out);
    assert_eq!(removed.len(), 2, "{removed:?}");
    let mut kept = vec![
        format!(".run.old-{dead}"),
        ".run.tmp-12x".to_string(),
        format!(".run.tmp-{me}"),
        format!(".runs.tmp-{dead}"),
        "run".to_string(),
        format!("run.kept-{dead}"),
    ];
    // Sorted like `names`: where this process's PID falls depends on its digits.
    kept.sort();
    assert_eq!(names(dir.path()), kept);
}

#[test]
fn a_staging_held_by_a_live_run_is_kept_whatever_its_pid() {
    // A run in another PID namespace (a container sharing the disk): its PID means nothing
    // here, but it holds its staging's lock. The lock is taken through another open file
    // description, which flock treats exactly like another process.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let dead = 999_999_999u32;
    let live_dir = dir.path().join(format!(".run.tmp-{dead}"));
    fs::create_dir(&live_dir).unwrap();
    fs::write(live_dir.join("model.json"), "x").unwrap();
    let live_file = dir.path().join(format!("run.tmp-{}", dead - 1));
    fs::write(&live_file, "x").unwrap();
    let held = [try_hold(&live_dir).unwrap(), try_hold(&live_file).unwrap()];
    assert!(clean_stale(&out).is_empty());
    assert!(live_dir.join("model.json").is_file() && live_file.is_file());
    assert_eq!(live_staging(&out).len(), 2);
    // A run's own staging holds its lock from the start: another process cannot take it.
    let staging = StagingDir::new(&dir.path().join("other"), false).unwrap();
    assert_eq!(
        try_hold(staging.dir()).unwrap_err().kind(),
        std::io::ErrorKind::WouldBlock
    );
    let mut staged = StagedFile::new(&dir.path().join("f.json"), false);
    let _f = staged.create().unwrap();
    assert_eq!(
        try_hold(staged.path()).unwrap_err().kind(),
        std::io::ErrorKind::WouldBlock
    );
    // Once the run is gone (its descriptors closed, as when it is killed), both are removed.
    drop(held);
    assert_eq!(clean_stale(&out).len(), 2);
    assert!(!live_dir.exists() && !live_file.exists());
}

#[test]
fn forced_replaces_a_regular_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    fs::write(&out, "old").unwrap();
    assert!(matches!(
        write_file(&out, b"new", false),
        Err(OutputError::Appeared { .. })
    ));
    fs::remove_file(beside(&out, "", ".kept")).unwrap();
    write_file(&out, b"new", true).unwrap();
    assert_eq!(read(&out), "new");
    assert_eq!(names(dir.path()), ["o.csv"]);
}

#[test]
fn a_staged_file_is_moved_into_place_or_removed_and_never_replaces_unasked() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("a.json");
    // Dropped before persisting: nothing is left, the target is untouched.
    let staged = StagedFile::new(&target, false);
    fs::write(staged.path(), "half").unwrap();
    assert!(staged.path().exists());
    drop(staged);
    assert!(fs::read_dir(dir.path()).unwrap().next().is_none());
    // Persisted: the file is at the target, the staged name gone.
    let mut staged = StagedFile::visible(&target, false);
    assert!(
        staged
            .path()
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("a.json.tmp-")
    );
    staged.create().unwrap().write_all(b"one").unwrap();
    staged.persist().unwrap();
    assert_eq!(fs::read_to_string(&target).unwrap(), "one");
    // Without force an existing target is kept, and so is the new result, aside.
    let staged = StagedFile::new(&target, false);
    fs::write(staged.path(), "two").unwrap();
    let err = staged.persist().unwrap_err();
    let OutputError::Appeared { kept, .. } = &err else {
        panic!("{err}");
    };
    assert_eq!(fs::read_to_string(&target).unwrap(), "one");
    assert_eq!(fs::read_to_string(kept).unwrap(), "two");
    fs::remove_file(kept).unwrap();
    // With force a regular file is replaced, a directory is not.
    let mut staged = StagedFile::keeping_extension(&target, false);
    assert!(staged.path().to_string_lossy().ends_with(".tmp.json"));
    fs::write(staged.path(), "three").unwrap();
    staged.set_force(true);
    staged.persist().unwrap();
    assert_eq!(fs::read_to_string(&target).unwrap(), "three");
    let sub = dir.path().join("sub");
    fs::create_dir(&sub).unwrap();
    let staged = StagedFile::new(&sub, true);
    fs::write(staged.path(), "x").unwrap();
    assert!(matches!(
        staged.persist(),
        Err(OutputError::NotReplaceable { .. })
    ));
    let mut left: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["a.json", "sub"]);
}

#[test]
fn a_staged_file_never_truncates_another_writers_file() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("log.mcap");
    let mut first = StagedFile::visible(&target, false);
    first.create().unwrap().write_all(b"first").unwrap();
    let mut second = StagedFile::visible(&target, false);
    assert_eq!(
        second.create().unwrap_err().kind(),
        std::io::ErrorKind::AlreadyExists
    );
    drop(second); // not its file: it must not remove it
    assert!(first.path().exists());
    first.persist().unwrap();
    assert_eq!(fs::read_to_string(&target).unwrap(), "first");
}

#[test]
fn errors_name_the_output_not_its_staging_directory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let staging = StagingDir::new(&out, false).unwrap();
    let cell = StagingDir::new(&staging.path("cells").join("c001"), false);
    // The cell's parent does not exist yet: created by StagingDir::new.
    let cell = cell.unwrap();
    let e = OutputError::Io {
        path: cell.path("model.json"),
        source: std::io::Error::other("No space left on device"),
    };
    let msg = in_user_terms(&e.to_string());
    assert_eq!(
        msg,
        format!(
            "{}: No space left on device",
            out.join("cells/c001/model.json").display()
        )
    );
    assert!(!msg.contains(".tmp-"), "{msg}");
}
