//! The shipped text encoder against the Python reference, semantic sanity, caching and broken assets.

use crate::common;

use burn::prelude::Device;
use tapmo::text::{CachedEncoder, MiniLm, TextEncoder, cosine};

fn encoder() -> MiniLm {
    MiniLm::load_default(&Device::flex()).expect("the shipped text encoder loads")
}

#[test]
fn matches_the_python_reference() {
    let golden: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(common::repo().join("tests/fixtures/minilm_golden.json"))
            .expect("golden file"),
    )
    .expect("json");
    let enc = encoder();
    let rows = golden["sentences"].as_array().expect("sentences");
    assert!(rows.len() >= 10);
    let (mut worst_token, mut worst_pooled) = (1.0f32, 1.0f32);
    for row in rows {
        let text = row["text"].as_str().expect("text");
        let ids: Vec<u32> = row["ids"]
            .as_array()
            .expect("ids")
            .iter()
            .map(|x| x.as_u64().expect("id") as u32)
            .collect();
        assert_eq!(
            enc.token_ids(text).expect("tokenize"),
            ids,
            "token ids of '{text}'"
        );
        let f = enc.encode(text).expect("encode");
        let tokens = row["tokens"].as_array().expect("tokens");
        assert_eq!(f.len, tokens.len(), "'{text}'");
        for (i, t) in tokens.iter().enumerate() {
            let r: Vec<f32> = t
                .as_array()
                .expect("token")
                .iter()
                .map(|x| x.as_f64().expect("f") as f32)
                .collect();
            let c = cosine(f.token(i), &r);
            worst_token = worst_token.min(c);
            assert!(c >= 0.999, "'{text}' token {i}: cosine {c}");
        }
        let pooled: Vec<f32> = row["pooled"]
            .as_array()
            .expect("pooled")
            .iter()
            .map(|x| x.as_f64().expect("f") as f32)
            .collect();
        let c = cosine(&f.pooled, &pooled);
        worst_pooled = worst_pooled.min(c);
        assert!(c >= 0.999, "'{text}' pooled: cosine {c}");
    }
    println!(
        "worst token cosine 1 − {:.1e}, worst sentence cosine 1 − {:.1e}",
        1.0 - worst_token,
        1.0 - worst_pooled
    );
}

#[test]
fn nearer_meanings_are_closer() {
    let enc = encoder();
    // (anchor, closer, farther)
    let triples = [
        (
            "a person walks slowly",
            "someone strolls",
            "a person punches",
        ),
        (
            "a man waves his hand",
            "someone says goodbye with a wave",
            "a man kicks a ball",
        ),
        ("a horse gallops", "a horse runs fast", "a fish swims"),
        (
            "someone jumps high",
            "a person leaps into the air",
            "someone sits down",
        ),
        (
            "the character turns left",
            "a person turns to the left",
            "a person raises both hands",
        ),
    ];
    for (a, near, far) in triples {
        let f = enc.encode_batch(&[a, near, far]).expect("encode");
        let (cn, cf) = (
            cosine(&f[0].pooled, &f[1].pooled),
            cosine(&f[0].pooled, &f[2].pooled),
        );
        println!("'{a}': '{near}' {cn:.3} > '{far}' {cf:.3}");
        assert!(cn > cf, "'{a}': '{near}' {cn} should beat '{far}' {cf}");
    }
}

#[test]
fn batches_equal_single_prompts_and_the_cache_serves_repeats() {
    let enc = CachedEncoder::new(encoder(), 4);
    let a = enc.encode("a person walks slowly").expect("encode");
    let batch = enc
        .inner()
        .encode_batch(&["jump", "a person walks slowly"])
        .expect("batch");
    // Padding in a batch must not change a prompt's features.
    for (x, y) in a.tokens.iter().zip(&batch[1].tokens) {
        assert!((x - y).abs() < 1e-4);
    }
    assert_eq!(enc.cached(), 1);
    let again = enc.encode("a person walks slowly").expect("encode");
    assert_eq!(a, again);
    assert_eq!(enc.cached(), 1);
    for p in ["a", "b", "c", "d", "e"] {
        enc.encode(p).expect("encode");
    }
    assert_eq!(enc.cached(), 4, "the cache is bounded");
    let (padded, mask) = a.padded(32);
    assert_eq!(padded.len(), 32 * 384);
    assert_eq!(mask.iter().filter(|m| !**m).count(), a.len);
}

#[test]
fn missing_or_corrupt_weights_are_clear_errors() {
    let (weights, tokenizer) = MiniLm::default_files();
    let dir = tempfile::tempdir().expect("tempdir");
    let device = Device::flex();
    let missing = dir.path().join("nope.bpk");
    let e = MiniLm::load(&missing, &tokenizer, &device)
        .err()
        .expect("missing file fails");
    let msg = e.to_string();
    assert!(
        msg.contains("nope.bpk") && msg.contains("convert_text_encoder.sh"),
        "{msg}"
    );
    let bytes = std::fs::read(&weights).expect("weights");
    for (name, cut) in [
        ("truncated.bpk", bytes.len() / 2),
        ("header.bpk", 64),
        ("empty.bpk", 0),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, &bytes[..cut]).expect("write");
        let e = MiniLm::load(&p, &tokenizer, &device)
            .err()
            .expect("corrupt file fails");
        assert!(
            e.to_string().contains(name) && e.to_string().contains("rebuild"),
            "{e}"
        );
    }
    let bad_tok = dir.path().join("tokenizer.json");
    std::fs::write(&bad_tok, b"{ not json").expect("write");
    let e = MiniLm::load(&weights, &bad_tok, &device)
        .err()
        .expect("bad tokenizer fails");
    assert!(e.to_string().contains("tokenizer.json"), "{e}");
}
