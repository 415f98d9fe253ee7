//! Material libraries: each material's name and its `map_Kd` texture statement, and the
//! file name of that statement after its options.
//!
//! Only what the conversion uses is read (`newmtl`, `map_Kd`); every other statement is
//! skipped, so no colour line however damaged can stop the read. The MTL format lets options
//! precede the file name (`map_Kd -s 1 1 1 -bm 0.5 skin.png`), each with its own number of
//! arguments; what follows the last option, spaces included, is the file name.

/// The materials of a library's text, with their names' indices, as `tobj` takes them:
/// each with its name and, where it has one, its `map_Kd` arguments as written.
pub fn materials(text: &str) -> tobj::MTLLoadResult {
    let mut result: tobj::MTLLoadResult = Ok((Vec::new(), Default::default()));
    let Ok((materials, names)) = &mut result else { return result };
    for line in text.split(['\n', '\r']) {
        let (keyword, rest) = split_word(line);
        if keyword == "newmtl" {
            names.insert(rest.trim().to_owned(), materials.len());
            materials.push(tobj::Material { name: rest.trim().to_owned(), ..Default::default() });
        } else if keyword == "map_Kd" {
            if let Some(m) = materials.last_mut() {
                m.diffuse_texture = Some(rest.trim().to_owned());
            }
        }
    }
    result
}

/// Options of texture statements and how many arguments each takes: a fixed count, or up
/// to three numbers (`-o`, `-s`, `-t` take u, and optionally v and w).
const OPTIONS: [(&str, Args); 13] = [
    ("-blendu", Args::Fixed(1)),
    ("-blendv", Args::Fixed(1)),
    ("-boost", Args::Fixed(1)),
    ("-cc", Args::Fixed(1)),
    ("-clamp", Args::Fixed(1)),
    ("-imfchan", Args::Fixed(1)),
    ("-mm", Args::Fixed(2)),
    ("-o", Args::UpToThreeNumbers),
    ("-s", Args::UpToThreeNumbers),
    ("-t", Args::UpToThreeNumbers),
    ("-texres", Args::Fixed(1)),
    ("-type", Args::Fixed(1)),
    ("-bm", Args::Fixed(1)),
];

#[derive(Debug, Clone, Copy)]
enum Args {
    Fixed(usize),
    UpToThreeNumbers,
}

/// The file name of a texture statement's arguments (what follows `map_Kd`), or `None` when
/// only options stand there.
///
/// ```
/// use bvh2gltf::body::mtl::texture_file;
/// assert_eq!(texture_file("-s 1 1 1 -clamp on my skin.png"), Some("my skin.png"));
/// assert_eq!(texture_file("-o 0.5 tex.jpg"), Some("tex.jpg"));
/// assert_eq!(texture_file("-bm"), None);
/// ```
pub fn texture_file(args: &str) -> Option<&str> {
    let mut rest = args.trim_start();
    loop {
        let (word, after) = split_word(rest);
        let Some((_, kind)) = OPTIONS.iter().find(|(name, _)| name.eq_ignore_ascii_case(word)) else { break };
        rest = after;
        match kind {
            Args::Fixed(n) => {
                for _ in 0..*n {
                    rest = split_word(rest).1;
                }
            }
            Args::UpToThreeNumbers => {
                for _ in 0..3 {
                    let (value, after) = split_word(rest);
                    if value.parse::<f64>().is_err() {
                        break;
                    }
                    rest = after;
                }
            }
        }
    }
    let name = rest.trim();
    (!name.is_empty()).then_some(name)
}

/// The first whitespace-separated word and what follows it (leading space removed).
fn split_word(s: &str) -> (&str, &str) {
    let s = s.trim_start();
    let end = s.find(char::is_whitespace).unwrap_or(s.len());
    let (word, rest) = s.split_at(end);
    (word, rest.trim_start())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn materials_and_their_textures_whatever_else_the_lines_hold() {
        let (materials, names) =
            materials("Kd 1\nnewmtl a\nKd 0.5 0.5\n0.5\nmap_Kd -s 2 a b.png\r\nnewmtl c\n").unwrap();
        assert_eq!(materials.len(), 2);
        assert_eq!(materials[0].diffuse_texture.as_deref(), Some("-s 2 a b.png"));
        assert_eq!((materials[1].name.as_str(), materials[1].diffuse_texture.as_deref()), ("c", None));
        assert_eq!(names.get("c"), Some(&1));
    }

    #[test]
    fn options_are_skipped_by_their_argument_counts() {
        assert_eq!(texture_file("tex.png"), Some("tex.png"));
        assert_eq!(texture_file("  -s 1 1 1 tex.png  "), Some("tex.png"));
        assert_eq!(texture_file("-s 2 tex.png"), Some("tex.png"));
        assert_eq!(texture_file("-o 0 0 -t 0.1 0.1 0.1 tex.png"), Some("tex.png"));
        assert_eq!(texture_file("-mm 0 1 -blendu on -blendv off -boost 2 -texres 512 a.jpg"), Some("a.jpg"));
        assert_eq!(texture_file("-imfchan r -type sphere -cc on -bm 1 b c.png"), Some("b c.png"));
        assert_eq!(texture_file("C:\\Users\\me\\My Textures\\tex.png"), Some("C:\\Users\\me\\My Textures\\tex.png"));
        assert_eq!(texture_file("-s 1 1 1"), None);
        assert_eq!(texture_file(""), None);
    }
}
