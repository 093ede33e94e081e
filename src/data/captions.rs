//! Natural-language captions for clips that only have labels: Bandai Namco content × style labels, and
//! Quaternius clip names with the character's kind. Phrasing is varied but deterministic (seeded by the
//! take id), so a dataset build is reproducible.

/// How high a raise take's raised hands go, measured on its motion (`data::build`): a quarter to a third
/// of the real raise clips never lift the hand past the top of the head (session 39), and captioned
/// from their label alone they taught "raise the hand high" to stop at the face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reach {
    /// Not measured (not a raise, or a body the measure cannot read): the label's phrasings.
    Unmeasured,
    /// Every raised hand passes the top of the head.
    AboveHead,
    /// Some raised hand stays below it.
    BelowHead,
}

/// Phrasings of a raise that stays below the top of the head: none says high, up in the air or above.
fn raise_below_head(content: &str) -> Option<&'static [&'static str]> {
    Some(match content {
        "raise-up-both-hands" => &[
            "raises both hands",
            "raises both arms",
            "lifts both hands to the shoulders",
            "raises both hands to head height",
            "raises both arms forward",
            "holds both hands up in front",
            "brings both hands up to the face",
            "raises both hands halfway",
        ],
        "raise-up-left-hand" => &[
            "raises the left hand",
            "raises the left arm",
            "lifts the left hand to the shoulder",
            "raises the left hand to head height",
            "raises the left arm forward",
            "holds the left hand up in front",
            "brings the left hand up to the face",
            "raises the left hand halfway",
        ],
        "raise-up-right-hand" => &[
            "raises the right hand",
            "raises the right arm",
            "lifts the right hand to the shoulder",
            "raises the right hand to head height",
            "raises the right arm forward",
            "holds the right hand up in front",
            "brings the right hand up to the face",
            "raises the right hand halfway",
        ],
        _ => return None,
    })
}

/// Phrasings of a raise whose hands pass the top of the head: the label's, and many that say so in
/// other words (held-out prompts then meet more than one way of saying "high").
fn raise_above_head(content: &str) -> Option<&'static [&'static str]> {
    Some(match content {
        "raise-up-both-hands" => &[
            "raises both hands",
            "raises both hands above the head",
            "lifts both hands above the head",
            "puts both hands up",
            "raises both hands high",
            "lifts both arms into the air",
            "holds both hands up high",
            "reaches up with both hands",
            "throws both arms up overhead",
            "thrusts both hands upward",
            "points both hands at the ceiling",
            "lifts both arms all the way up",
            "raises both hands up to full height",
            "extends both arms upward above the head",
        ],
        "raise-up-left-hand" => &[
            "raises the left hand",
            "raises the left hand above the head",
            "lifts the left arm above the head",
            "puts the left hand up",
            "raises the left hand high",
            "lifts the left arm into the air",
            "holds the left hand up high",
            "reaches up with the left hand",
            "throws the left arm up overhead",
            "thrusts the left hand upward",
            "points the left hand at the ceiling",
            "lifts the left arm all the way up",
            "raises the left hand up to full height",
            "extends the left arm upward above the head",
        ],
        "raise-up-right-hand" => &[
            "raises the right hand",
            "raises the right hand above the head",
            "lifts the right arm above the head",
            "puts the right hand up",
            "raises the right hand high",
            "lifts the right arm into the air",
            "holds the right hand up high",
            "reaches up with the right hand",
            "throws the right arm up overhead",
            "thrusts the right hand upward",
            "points the right hand at the ceiling",
            "lifts the right arm all the way up",
            "raises the right hand up to full height",
            "extends the right arm upward above the head",
        ],
        _ => return None,
    })
}

/// Whether a content label is a raise whose captions depend on its [`Reach`], and which hands it
/// raises (left, right), as the take's own sides (before any mirroring).
pub fn raised_hands(content: &str) -> Option<[bool; 2]> {
    match content {
        "raise-up-both-hands" => Some([true, true]),
        "raise-up-left-hand" => Some([true, false]),
        "raise-up-right-hand" => Some([false, true]),
        _ => None,
    }
}

/// Phrasings of a content label as a predicate after a subject ("{s} walks forward").
fn content_phrases(content: &str) -> Option<&'static [&'static str]> {
    Some(match content {
        "walk" => &[
            "walks forward",
            "walks straight ahead",
            "takes a walk forward",
            "strolls forward",
            "walks ahead at a steady pace",
            "moves forward on foot",
            "is walking forward",
            "paces forward",
        ],
        "walk-back" => &[
            "walks backwards",
            "steps backwards",
            "walks back",
            "moves backwards on foot",
            "backs up step by step",
            "retreats walking backwards",
            "walks in reverse",
            "takes steps backwards",
        ],
        "walk-left" => &[
            "walks to the left",
            "walks sideways to the left",
            "steps to the left",
            "moves left on foot",
            "sidesteps to the left",
            "walks leftwards",
            "shuffles to the left",
            "walks off to the left side",
        ],
        "walk-right" => &[
            "walks to the right",
            "walks sideways to the right",
            "steps to the right",
            "moves right on foot",
            "sidesteps to the right",
            "walks rightwards",
            "shuffles to the right",
            "walks off to the right side",
        ],
        "walk-turn-left" => &[
            "walks and turns left",
            "walks forward then turns to the left",
            "turns left while walking",
            "walks and makes a left turn",
            "walks in a curve to the left",
            "heads forward and turns left",
            "walks, turning to the left",
            "walks around to the left",
        ],
        "walk-turn-right" => &[
            "walks and turns right",
            "walks forward then turns to the right",
            "turns right while walking",
            "walks and makes a right turn",
            "walks in a curve to the right",
            "heads forward and turns right",
            "walks, turning to the right",
            "walks around to the right",
        ],
        "run" => &[
            "runs forward",
            "runs",
            "jogs forward",
            "runs straight ahead",
            "is running",
            "runs at a good pace",
            "breaks into a run",
            "runs ahead",
        ],
        "dash" => &[
            "sprints forward",
            "dashes ahead",
            "runs very fast",
            "sprints",
            "dashes forward at full speed",
            "races ahead",
            "bolts forward",
            "runs as fast as possible",
        ],
        "bow" => &[
            "bows",
            "bows politely",
            "takes a bow",
            "bends forward in a bow",
            "makes a respectful bow",
            "bows from the waist",
            "gives a deep bow",
            "bows down",
        ],
        "bye" => &[
            "waves goodbye",
            "says goodbye with a wave",
            "waves a hand to say bye",
            "gives a farewell wave",
            "waves bye",
            "waves farewell",
            "raises a hand and waves goodbye",
            "bids farewell with a wave",
        ],
        "byebye" => &[
            "waves goodbye with both hands",
            "waves both hands to say bye",
            "waves both arms goodbye",
            "gives a big two-handed wave",
            "waves farewell with both hands",
            "says bye bye waving both hands",
            "waves both hands in farewell",
            "waves goodbye enthusiastically",
        ],
        "call" => &[
            "calls someone over",
            "beckons someone to come",
            "waves someone over",
            "gestures for someone to come closer",
            "calls out and beckons",
            "signals someone to approach",
            "beckons with a hand",
            "calls someone with a gesture",
        ],
        "guide" => &[
            "points the way",
            "guides someone with a gesture",
            "shows the way with an arm",
            "gestures in a direction",
            "points to guide someone",
            "directs someone with a hand",
            "indicates the way",
            "gives directions with a gesture",
        ],
        "respond" => &[
            "responds with a gesture",
            "answers with a nod and a gesture",
            "reacts and responds",
            "replies with a gesture",
            "acknowledges someone",
            "responds to a call",
            "gives a reply with the hands",
            "nods in response",
        ],
        "punch" => &[
            "punches",
            "throws a punch",
            "punches forward",
            "strikes with a fist",
            "throws a jab",
            "punches the air",
            "hits out with a punch",
            "delivers a punch",
        ],
        "kick" => &[
            "kicks",
            "kicks forward",
            "throws a kick",
            "kicks with one leg",
            "does a kick",
            "kicks the air",
            "delivers a kick",
            "strikes with a kick",
        ],
        "slash" => &[
            "slashes with a sword",
            "swings a sword",
            "makes a slashing attack",
            "cuts with a blade",
            "slashes forward",
            "swings a blade in a slash",
            "strikes with a sword",
            "performs a sword slash",
        ],
        "dance-short" | "dance-long" => &[
            "dances",
            "does a short dance",
            "dances happily",
            "moves to a rhythm",
            "performs a dance",
            "dances in place",
            "grooves to music",
            "breaks into a dance",
        ],
        "wave-both-hands" => &[
            "waves both hands",
            "waves with both hands",
            "waves both arms",
            "raises both hands and waves",
            "waves both hands above the head",
            "gives a two-handed wave",
            "waves hello with both hands",
            "waves both arms in the air",
        ],
        "wave-left-hand" => &[
            "waves the left hand",
            "waves with the left hand",
            "raises the left hand and waves",
            "gives a wave with the left hand",
            "waves hello with the left hand",
            "waves the left arm",
            "waves using the left hand",
            "lifts the left hand to wave",
        ],
        "wave-right-hand" => &[
            "waves the right hand",
            "waves with the right hand",
            "raises the right hand and waves",
            "gives a wave with the right hand",
            "waves hello with the right hand",
            "waves the right arm",
            "waves using the right hand",
            "lifts the right hand to wave",
        ],
        "raise-up-both-hands" => &[
            "raises both hands",
            "raises both arms up",
            "lifts both hands above the head",
            "puts both hands up",
            "raises both hands high",
            "lifts both arms into the air",
            "holds both hands up",
            "reaches up with both hands",
        ],
        "raise-up-left-hand" => &[
            "raises the left hand",
            "raises the left arm",
            "lifts the left hand up",
            "puts the left hand up",
            "raises the left hand high",
            "lifts the left arm into the air",
            "holds the left hand up",
            "reaches up with the left hand",
        ],
        "raise-up-right-hand" => &[
            "raises the right hand",
            "raises the right arm",
            "lifts the right hand up",
            "puts the right hand up",
            "raises the right hand high",
            "lifts the right arm into the air",
            "holds the right hand up",
            "reaches up with the right hand",
        ],
        _ => return None,
    })
}

/// How a style shows in a caption: as the subject, or as a manner after the predicate.
struct Style {
    subjects: &'static [&'static str],
    manners: &'static [&'static str],
}

fn style(style: &str) -> Option<Style> {
    let s = |subjects, manners| Some(Style { subjects, manners });
    match style {
        "normal" => s(
            &["a person", "someone", "a man", "a woman"],
            &[
                "normally",
                "in a normal way",
                "casually",
                "in an ordinary manner",
            ],
        ),
        "happy" => s(
            &[
                "a happy person",
                "a cheerful person",
                "someone in a good mood",
                "a joyful person",
            ],
            &["happily", "cheerfully", "joyfully", "with a bounce"],
        ),
        "sad" => s(
            &[
                "a sad person",
                "an unhappy person",
                "someone feeling down",
                "a gloomy person",
            ],
            &["sadly", "gloomily", "with drooping shoulders", "dejectedly"],
        ),
        "angry" => s(
            &[
                "an angry person",
                "a furious person",
                "someone in a rage",
                "an irritated person",
            ],
            &["angrily", "furiously", "aggressively", "in a rage"],
        ),
        "proud" => s(
            &[
                "a proud person",
                "a confident person",
                "someone full of pride",
                "a self-assured person",
            ],
            &["proudly", "confidently", "with the chest out", "with pride"],
        ),
        "not-confident" => s(
            &[
                "a shy person",
                "an unsure person",
                "a timid person",
                "a nervous person",
            ],
            &["shyly", "timidly", "hesitantly", "without confidence"],
        ),
        "masculinity" | "masculine" => s(
            &["a man", "a masculine person", "a burly man", "a strong man"],
            &[
                "in a masculine way",
                "with a manly gait",
                "boldly",
                "in a macho manner",
            ],
        ),
        "feminine" => s(
            &["a woman", "a feminine person", "a graceful woman", "a lady"],
            &["in a feminine way", "gracefully", "elegantly", "daintily"],
        ),
        "childish" | "youthful" => s(
            &["a child", "a young person", "a kid", "a youthful person"],
            &[
                "playfully",
                "like a child",
                "youthfully",
                "with youthful energy",
            ],
        ),
        "old" | "elderly" => s(
            &[
                "an elderly person",
                "an old person",
                "an old man",
                "a senior",
            ],
            &[
                "slowly like an old person",
                "with an elderly gait",
                "stiffly",
                "like an old man",
            ],
        ),
        "tired" | "exhausted" => s(
            &[
                "a tired person",
                "an exhausted person",
                "a weary person",
                "someone worn out",
            ],
            &["wearily", "tiredly", "with exhaustion", "sluggishly"],
        ),
        "active" => s(
            &[
                "an energetic person",
                "an active person",
                "a lively person",
                "someone full of energy",
            ],
            &["energetically", "actively", "briskly", "with energy"],
        ),
        "musical" => s(
            &[
                "a performer",
                "a musical performer",
                "a dancer",
                "a showman",
            ],
            &[
                "theatrically",
                "like in a musical",
                "with flair",
                "rhythmically",
            ],
        ),
        "giant" => s(
            &[
                "a giant",
                "a huge person",
                "a heavy giant",
                "a big lumbering person",
            ],
            &[
                "heavily like a giant",
                "with big heavy steps",
                "ponderously",
                "like a giant",
            ],
        ),
        "chimpira" => s(
            &["a thug", "a punk", "a delinquent", "a street thug"],
            &[
                "like a thug",
                "with a swagger",
                "in a tough-guy manner",
                "menacingly",
            ],
        ),
        _ => None,
    }
}

/// A small, seedable choice (SplitMix64 step).
fn pick(seed: &mut u64, n: usize) -> usize {
    *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) % n.max(1) as u64) as usize
}

/// FNV-1a of `s`: seeds that stay the same across builds and machines.
pub(crate) fn hash(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// `count` distinct captions for a Bandai take, e.g. content "walk-turn-left", style "elderly".
///
/// Each is a phrasing of the content with the style as the subject or as a manner, then reworded at
/// random ([`reword`]: synonyms, other subjects, the manner moved to the front) so that a prompt need not
/// match any training caption word for word.
pub fn bandai_captions(
    content: &str,
    style_label: &str,
    take_id: &str,
    count: usize,
    reach: Reach,
) -> Option<Vec<String>> {
    let phrases = match reach {
        Reach::AboveHead => raise_above_head(content),
        Reach::BelowHead => raise_below_head(content),
        Reach::Unmeasured => None,
    }
    .or_else(|| content_phrases(content))?;
    let st = style(style_label)?;
    let mut seed = hash(take_id);
    let mut out: Vec<String> = Vec::new();
    let mut tries = 0;
    while out.len() < count && tries < count * 20 {
        tries += 1;
        let p = phrases[pick(&mut seed, phrases.len())];
        // Half the captions carry the style in the subject, half as a manner ("someone … wearily").
        let c = if style_label == "normal" || pick(&mut seed, 2) == 0 {
            format!("{} {p}", st.subjects[pick(&mut seed, st.subjects.len())])
        } else {
            let subject = GENERIC_SUBJECTS[pick(&mut seed, GENERIC_SUBJECTS.len())];
            let manner = st.manners[pick(&mut seed, st.manners.len())];
            // The manner after the action, or before the sentence.
            if pick(&mut seed, 4) == 0 && !manner.starts_with("like") && !manner.starts_with("with")
            {
                format!("{} {subject} {p}", capitalised_comma(manner))
            } else {
                format!("{subject} {p} {manner}")
            }
        };
        let c = if pick(&mut seed, 3) > 0 {
            reword(&c, &mut seed)
        } else {
            c
        };
        if !out.contains(&c) {
            out.push(c);
        }
    }
    Some(out)
}

/// Subjects for captions whose style is carried by the manner.
const GENERIC_SUBJECTS: [&str; 10] = [
    "a person",
    "someone",
    "a character",
    "somebody",
    "a man",
    "a woman",
    "a figure",
    "the character",
    "a guy",
    "the person",
];

fn capitalised_comma(manner: &str) -> String {
    let mut c = manner.chars();
    match c.next() {
        Some(f) => format!("{}{},", f.to_uppercase(), c.as_str()),
        None => String::new(),
    }
}

/// Word-level rewordings: each phrase (whole words) may become one of its alternatives.
const REWORDINGS: &[(&str, &[&str])] = &[
    ("raises", &["lifts", "brings up", "puts up", "holds up"]),
    ("lifts", &["raises", "brings up"]),
    (
        "above the head",
        &[
            "over the head",
            "overhead",
            "up over the head",
            "above its head",
        ],
    ),
    ("into the air", &["up in the air", "skyward", "up high"]),
    (
        "hand high",
        &[
            "hand up high",
            "hand all the way up",
            "hand as high as possible",
        ],
    ),
    (
        "hands high",
        &[
            "hands up high",
            "hands all the way up",
            "hands as high as possible",
        ],
    ),
    ("the left hand", &["the left arm", "its left hand"]),
    ("the right hand", &["the right arm", "its right hand"]),
    ("both hands", &["both arms", "its hands"]),
    (
        "walks forward",
        &[
            "walks ahead",
            "walks forwards",
            "goes forward on foot",
            "steps forward",
        ],
    ),
    ("walks", &["strolls", "ambles", "is walking"]),
    ("runs", &["runs along", "is running"]),
    ("forward", &["ahead", "forwards", "to the front"]),
    (
        "very fast",
        &["really fast", "at top speed", "extremely quickly"],
    ),
    ("sprints", &["dashes", "races", "runs flat out"]),
    (
        "turns left",
        &[
            "turns to the left",
            "veers left",
            "curves left",
            "swings left",
        ],
    ),
    (
        "turns right",
        &[
            "turns to the right",
            "veers right",
            "curves right",
            "swings right",
        ],
    ),
    ("to the left", &["leftwards", "towards the left"]),
    ("to the right", &["rightwards", "towards the right"]),
    ("waves", &["gives a wave"]),
    ("bows", &["bows down", "bends in a bow"]),
    ("kicks", &["kicks out", "delivers a kick"]),
    ("punches", &["throws a punch", "strikes out"]),
    ("a person", &["a human", "an individual", "a figure"]),
    ("someone", &["somebody", "a person"]),
];

/// `caption` with each rewordable phrase replaced at random (about half of them), whole words only.
pub fn reword(caption: &str, seed: &mut u64) -> String {
    let words: Vec<&str> = caption.split(' ').collect();
    let mut out: Vec<String> = Vec::with_capacity(words.len());
    let mut i = 0;
    'words: while i < words.len() {
        // Longest phrase first: "walks forward" before "walks".
        for len in (1..=3).rev() {
            if i + len > words.len() {
                continue;
            }
            let phrase = words[i..i + len].join(" ");
            // Punctuation stays on the last word.
            let (bare, tail) = match phrase.find([',', '.']) {
                Some(k) if k + 1 == phrase.len() => (&phrase[..k], &phrase[k..]),
                _ => (phrase.as_str(), ""),
            };
            if let Some((_, alts)) = REWORDINGS.iter().find(|(from, _)| *from == bare) {
                let c = pick(seed, 2 * alts.len());
                // "waves the left hand" → "gives a wave with the left hand", not "… a wave the …";
                // "waves someone over" stays.
                let next = words.get(i + len).filter(|_| tail.is_empty());
                let noun = c < alts.len() && alts[c].ends_with(" a wave");
                let with =
                    noun && next.is_some_and(|w| ["the", "both", "its", "one", "a"].contains(w));
                if c < alts.len() && !(noun && next == Some(&"someone")) {
                    out.push(format!(
                        "{}{}{tail}",
                        alts[c],
                        if with { " with" } else { "" }
                    ));
                } else {
                    out.push(phrase.clone());
                }
                i += len;
                continue 'words;
            }
        }
        out.push(words[i].to_string());
        i += 1;
    }
    let mut s = out.join(" ");
    // "brings up both arms up": one "up" is enough.
    while s.split(' ').filter(|w| *w == "up").count() > 1 {
        match s.rfind(" up") {
            Some(k) => s.replace_range(k..k + 3, ""),
            None => break,
        }
    }
    s
}

/// The captions of a Bandai take from its id (`dataset-2_walk-turn-left_elderly_003`), as a build
/// makes them; `None` for an id that is not a Bandai take or has no phrasing.
pub fn captions_of_take_id(take_id: &str, count: usize, reach: Reach) -> Option<Vec<String>> {
    let mut parts = take_id.split('_');
    let (_, content, style) = (parts.next()?, parts.next()?, parts.next()?);
    bandai_captions(content, style, take_id, count, reach)
}

/// The content label of a Bandai take id (`dataset-2_walk-turn-left_elderly_003` → `walk-turn-left`).
pub fn content_of_take_id(take_id: &str) -> &str {
    take_id.split('_').nth(1).unwrap_or("")
}

/// A caption of the mirror-image motion: "left" and "right" swap (as words and word stems: "leftward",
/// "left-hand"), "clockwise" and "counterclockwise" too.
pub fn mirrored_caption(caption: &str) -> String {
    let swap = |w: &str| -> String {
        for (a, b) in [
            ("counterclockwise", "clockwise"),
            ("anticlockwise", "clockwise"),
            ("clockwise", "counterclockwise"),
            ("left", "right"),
            ("right", "left"),
        ] {
            if let Some(rest) = w.strip_prefix(a) {
                return format!("{b}{rest}");
            }
            let cap = a[..1].to_uppercase() + &a[1..];
            if let Some(rest) = w.strip_prefix(cap.as_str()) {
                return format!("{}{}{rest}", b[..1].to_uppercase(), &b[1..]);
            }
        }
        w.to_string()
    };
    let mut out = String::with_capacity(caption.len());
    let mut word = String::new();
    for c in caption.chars() {
        if c.is_alphabetic() {
            word.push(c);
        } else {
            out.push_str(&swap(&word));
            word.clear();
            out.push(c);
        }
    }
    out.push_str(&swap(&word));
    out
}

/// Clip names that are not motions (poses, prop handling) are dropped.
pub fn is_motion_clip(name: &str) -> bool {
    let n = name.rsplit('|').next().unwrap_or(name).to_ascii_lowercase();
    ![
        "tpose", "t-pose", "t_pose", "pose", "weapon", "gun", "holding", "pickup", "shoot",
    ]
    .iter()
    .any(|k| n.contains(k))
}

/// A caption for a Quaternius clip of a character of `kind` ("horse", "fish", "robot", "knight" …), or
/// `None` when the clip is not a motion or its name is unknown.
pub fn quaternius_caption(kind: &str, clip: &str) -> Option<String> {
    if !is_motion_clip(clip) {
        return None;
    }
    let n = clip.rsplit('|').next().unwrap_or(clip).to_ascii_lowercase();
    let has = |k: &str| n.contains(k);
    let verb = if has("swimming_fast") || has("swim_fast") {
        "swims fast"
    } else if has("swim") {
        "swims"
    } else if has("gallop_jump") {
        "gallops and jumps"
    } else if has("gallop") {
        "gallops"
    } else if has("run") || has("sprint") {
        "runs"
    } else if has("walk") {
        "walks"
    } else if has("jump") {
        "jumps"
    } else if has("idle") {
        "stands idle"
    } else if has("death") || has("die") {
        "dies and falls down"
    } else if has("hitre") || has("hit_re") || has("hit") {
        "reacts to being hit"
    } else if has("headbutt") {
        "attacks with a headbutt"
    } else if has("kick") {
        "kicks"
    } else if has("punch") {
        "punches"
    } else if has("bite") {
        "bites"
    } else if has("slash") || has("sword") {
        "slashes"
    } else if has("attack") {
        "attacks"
    } else if has("dance") {
        "dances"
    } else if has("wave") || has("hello") {
        "waves hello"
    } else if has("yes") {
        "nods yes"
    } else if has("no") {
        "shakes its head no"
    } else if has("eat") {
        "eats"
    } else if has("fly") {
        "flies"
    } else if has("duck") {
        "ducks down"
    } else if has("roll") {
        "rolls"
    } else {
        return None;
    };
    let article = if kind.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    Some(format!("{article} {kind} {verb}"))
}

/// What a Quaternius character is, for its captions, from its path in the pack ("animals_pack/ShibaInu.glb"
/// → "dog"); an unknown name falls back to its pack's kind.
pub fn character_kind(rel: &str) -> String {
    let file = rel.rsplit('/').next().unwrap_or(rel);
    let n = file.trim_end_matches(".glb").to_ascii_lowercase();
    let pack = rel.split('/').next().unwrap_or("");
    let table: &[(&str, &str)] = &[
        ("horse", "horse"),
        ("husky", "dog"),
        ("shibainu", "dog"),
        ("wolf", "wolf"),
        ("fox", "fox"),
        ("stag", "stag"),
        ("deer", "deer"),
        ("alpaca", "alpaca"),
        ("bull", "bull"),
        ("cow", "cow"),
        ("donkey", "donkey"),
        ("apatosaurus", "dinosaur"),
        ("parasaurolophus", "dinosaur"),
        ("stegosaurus", "dinosaur"),
        ("trex", "dinosaur"),
        ("triceratops", "dinosaur"),
        ("velociraptor", "dinosaur"),
        ("frog", "frog"),
        ("rat", "rat"),
        ("snake", "snake"),
        ("spider", "spider"),
        ("wasp", "wasp"),
        ("bee", "bee"),
        ("crab", "crab"),
        ("skull", "skull monster"),
        ("dolphin", "dolphin"),
        ("shark", "shark"),
        ("whale", "whale"),
        ("manta", "manta ray"),
        ("clownfish", "fish"),
        ("fish", "fish"),
        ("mech_", "robot"),
        ("astronaut", "astronaut"),
        ("enemy_flying", "flying robot"),
        ("enemy", "monster"),
        ("knight", "knight"),
    ];
    if let Some((_, kind)) = table.iter().find(|(k, _)| n.contains(k)) {
        return (*kind).to_string();
    }
    match pack {
        "modular_men" => "man",
        "modular_women" => "woman",
        "mech_pack" => "robot",
        "fish_pack" | "cute_fish_pack" => "fish",
        "animals_pack" => "animal",
        _ => "character",
    }
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bandai_captions_are_varied_and_deterministic() {
        let a = bandai_captions(
            "walk-turn-left",
            "elderly",
            "dataset-2_walk-turn-left_elderly_003",
            6,
            Reach::Unmeasured,
        )
        .unwrap();
        let b = bandai_captions(
            "walk-turn-left",
            "elderly",
            "dataset-2_walk-turn-left_elderly_003",
            6,
            Reach::Unmeasured,
        )
        .unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), 6);
        assert!(a.iter().all(|c| c.contains("left")), "{a:?}");
        let other = bandai_captions(
            "walk-turn-left",
            "elderly",
            "dataset-2_walk-turn-left_elderly_004",
            6,
            Reach::Unmeasured,
        )
        .unwrap();
        assert_ne!(a, other, "another take gets other phrasings");
        assert!(bandai_captions("fly", "normal", "x", 3, Reach::Unmeasured).is_none());
    }

    #[test]
    fn a_raise_below_the_head_is_never_captioned_high_and_one_above_it_may_say_so() {
        let high = [
            "high",
            "above",
            "over",
            "air",
            "sky",
            "reaches up",
            "overhead",
        ];
        for content in [
            "raise-up-left-hand",
            "raise-up-right-hand",
            "raise-up-both-hands",
        ] {
            let (mut above_said, mut below) = (false, 0);
            for k in 0..40 {
                let id = format!("dataset-2_{content}_normal_{k:03}");
                let low = bandai_captions(content, "normal", &id, 6, Reach::BelowHead).unwrap();
                for c in &low {
                    assert!(!high.iter().any(|h| c.contains(h)), "{c:?} of a low raise");
                    below += 1;
                }
                let up = bandai_captions(content, "normal", &id, 6, Reach::AboveHead).unwrap();
                above_said |= up.iter().any(|c| c.contains("above") || c.contains("over"));
                // The side stays the label's.
                let side = if content.contains("left") {
                    "left"
                } else {
                    "right"
                };
                if !content.contains("both") {
                    assert!(
                        low.iter().chain(&up).all(|c| c.contains(side)),
                        "{low:?} {up:?}"
                    );
                }
            }
            assert!(above_said && below > 0, "{content}");
        }
        assert_eq!(raised_hands("raise-up-left-hand"), Some([true, false]));
        assert_eq!(raised_hands("walk"), None);
    }

    const CONTENTS: [&str; 24] = [
        "walk",
        "walk-back",
        "walk-left",
        "walk-right",
        "walk-turn-left",
        "walk-turn-right",
        "run",
        "dash",
        "bow",
        "bye",
        "byebye",
        "call",
        "guide",
        "respond",
        "punch",
        "kick",
        "slash",
        "dance-short",
        "wave-both-hands",
        "wave-left-hand",
        "wave-right-hand",
        "raise-up-both-hands",
        "raise-up-left-hand",
        "raise-up-right-hand",
    ];

    #[test]
    fn no_training_caption_is_a_held_out_prompt() {
        use crate::eval::prompts::Check;
        let held: std::collections::HashSet<String> = Check::ALL
            .iter()
            .flat_map(|c| c.held_out().iter().map(|p| p.to_lowercase()))
            .collect();
        let styles = [
            "normal",
            "happy",
            "elderly",
            "exhausted",
            "active",
            "youthful",
            "feminine",
            "masculine",
        ];
        let mut seen = 0;
        for c in CONTENTS {
            for st in styles {
                for n in 0..60 {
                    let id = format!("dataset-2_{c}_{st}_{n:03}");
                    for reach in [Reach::Unmeasured, Reach::AboveHead, Reach::BelowHead] {
                        for cap in bandai_captions(c, st, &id, 6, reach).unwrap_or_default() {
                            for cap in [cap.clone(), mirrored_caption(&cap)] {
                                assert!(!held.contains(&cap.to_lowercase()), "{id}: {cap}");
                                seen += 1;
                            }
                        }
                    }
                }
            }
        }
        assert!(seen > 150_000, "{seen}");
    }

    #[test]
    fn every_content_and_style_has_enough_phrasings() {
        for c in CONTENTS {
            assert!(content_phrases(c).is_some_and(|p| p.len() >= 8), "{c}");
        }
        for s in [
            "normal",
            "happy",
            "sad",
            "angry",
            "proud",
            "not-confident",
            "masculinity",
            "feminine",
            "childish",
            "old",
            "tired",
            "active",
            "musical",
            "giant",
            "chimpira",
            "elderly",
            "exhausted",
            "masculine",
            "youthful",
        ] {
            let st = style(s).unwrap_or_else(|| panic!("{s}"));
            assert!(st.subjects.len() >= 4 && st.manners.len() >= 4, "{s}");
        }
    }

    #[test]
    fn rewording_keeps_the_side_and_the_action_and_varies_the_words() {
        let mut seed = 7;
        let all: Vec<String> = (0..40)
            .map(|_| reword("a person raises the left hand high", &mut seed))
            .collect();
        let distinct: std::collections::HashSet<&String> = all.iter().collect();
        assert!(distinct.len() >= 6, "{distinct:?}");
        assert!(all.iter().all(|c| c.contains("left")), "{all:?}");
        assert_eq!(reword("a bright walk.", &mut seed), "a bright walk.");
        // A verb reworded into a noun keeps its object: "gives a wave with both hands".
        for _ in 0..20 {
            let c = reword("a man waves someone over", &mut seed);
            assert!(c.starts_with("a man waves ") && c.ends_with(" over"), "{c}");
            let c = reword("someone waves both hands", &mut seed);
            let verb = c.contains(" waves ") || c.contains(" gives a wave with ");
            assert!(
                verb && !c.contains("a wave both") && !c.contains("a wave its"),
                "{c}"
            );
        }
        let caps = captions_of_take_id(
            "dataset-2_raise-up-left-hand_elderly_003",
            6,
            Reach::Unmeasured,
        )
        .unwrap();
        assert_eq!(caps.len(), 6);
        assert!(caps.iter().all(|c| c.contains("left")), "{caps:?}");
    }

    #[test]
    fn mirrored_captions_swap_the_sides() {
        assert_eq!(
            mirrored_caption("Someone waves with the left hand, then turns right."),
            "Someone waves with the right hand, then turns left."
        );
        assert_eq!(
            mirrored_caption("a man spins clockwise and steps leftward; Left-handed"),
            "a man spins counterclockwise and steps rightward; Right-handed"
        );
        assert_eq!(mirrored_caption("a bright walk"), "a bright walk");
    }

    #[test]
    fn quaternius_clip_captions() {
        assert_eq!(
            quaternius_caption("horse", "AnimalArmature|Gallop").as_deref(),
            Some("a horse gallops")
        );
        assert_eq!(
            quaternius_caption("fish", "Fish_Armature|Swimming_Fast").as_deref(),
            Some("a fish swims fast")
        );
        assert_eq!(
            quaternius_caption("robot", "Wave").as_deref(),
            Some("a robot waves hello")
        );
        assert_eq!(
            quaternius_caption("astronaut", "Walk").as_deref(),
            Some("an astronaut walks")
        );
        assert_eq!(
            quaternius_caption("person", "Run_Gun"),
            None,
            "prop clips are dropped"
        );
        assert_eq!(quaternius_caption("person", "T-Pose"), None);
    }
}
