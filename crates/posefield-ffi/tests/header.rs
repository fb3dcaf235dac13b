//! The checked-in header is what cbindgen makes of the crate now: a change to the ABI that did not
//! regenerate `include/posefield.h` fails here. `POSEFIELD_BLESS=1` writes it instead.

use std::path::PathBuf;

fn generated() -> String {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(&dir)
        .with_config(config)
        .generate()
        .expect("cbindgen could not read the crate");
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).expect("the header is UTF-8")
}

#[test]
fn the_checked_in_header_is_current() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("include/posefield.h");
    let header = generated();
    if std::env::var("POSEFIELD_BLESS").as_deref() == Ok("1") {
        std::fs::write(&path, &header).unwrap();
        return;
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == header,
        "{} is stale: regenerate it with POSEFIELD_BLESS=1 cargo test -p posefield-ffi --test header",
        path.display()
    );
}

#[test]
fn the_header_declares_every_function_the_library_exports() {
    let header = generated();
    let source: String = std::fs::read_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src"))
        .unwrap()
        .map(|entry| std::fs::read_to_string(entry.unwrap().path()).unwrap())
        .collect();
    let exported: Vec<&str> = source
        .split("extern \"C\" fn ")
        .skip(1)
        .map(|rest| rest.split('(').next().unwrap())
        .collect();
    assert!(exported.len() > 40, "{exported:?}");
    for name in exported {
        assert!(
            header.contains(&format!("{name}(")),
            "{name} is not in the header"
        );
    }
}
