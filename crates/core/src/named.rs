//! Names for the option enums of every stage, so that every front end (the CLI, the Python
//! package) parses and prints them the same way.

/// For a fieldless `Copy` enum: `ALL` (every variant), `NAMES`, `name()`, `Display` and a
/// case-insensitive `FromStr` whose error lists the names.
///
/// ```
/// #[derive(Clone, Copy, Debug, PartialEq)]
/// enum Shape { Round, Square }
/// hdrkit_core::named_enum!(Shape, "shape", { Round => "round", Square => "square" });
/// assert_eq!("SQUARE".parse::<Shape>(), Ok(Shape::Square));
/// assert_eq!(Shape::Round.to_string(), "round");
/// assert_eq!("oval".parse::<Shape>().unwrap_err(), "unknown shape 'oval' (round, square)");
/// ```
#[macro_export]
macro_rules! named_enum {
    ($t:ident, $what:literal, { $($v:ident => $n:literal),+ $(,)? }) => {
        impl $t {
            /// Every variant, in declaration order.
            pub const ALL: &'static [$t] = &[$($t::$v),+];
            /// Every variant's name, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$($n),+];

            /// The variant's name (what `FromStr` reads and `Display` writes).
            pub fn name(self) -> &'static str {
                match self {
                    $($t::$v => $n),+
                }
            }
        }

        impl ::std::fmt::Display for $t {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl ::std::str::FromStr for $t {
            type Err = String;

            /// A name of `NAMES`, in any case.
            fn from_str(s: &str) -> ::std::result::Result<Self, String> {
                $t::ALL
                    .iter()
                    .copied()
                    .find(|k| k.name().eq_ignore_ascii_case(s.trim()))
                    .ok_or_else(|| {
                        format!("unknown {} '{}' ({})", $what, s, $t::NAMES.join(", "))
                    })
            }
        }
    };
}
