//! The campaign journal: records read back exactly (every `f64`, NaN and infinities, any
//! text), a torn last line dropped and cut off, a damaged or foreign journal refused.

use proptest::prelude::*;
use std::io::Write;
use uam_report::journal::{
    parse_record_line, read_journal, record_line, Journal, JournalHeader, TornLine,
};
use uam_sim::campaign::{CaseStatus, RunRecord, RUN_METRICS};

fn header() -> JournalHeader {
    JournalHeader::new(
        "small",
        "0123456789abcdef",
        8,
        [2, 6],
        &["NTSTW".into(), "PD".into()],
        &["events[0].mass".into()],
    )
}

fn record(run: usize, controller: &str, x: f64) -> RunRecord {
    let mut metrics = vec![f64::NAN; RUN_METRICS.len()];
    metrics[0] = x;
    metrics[1] = -0.0;
    metrics[2] = f64::INFINITY;
    metrics[3] = 5e-324;
    RunRecord {
        run,
        controller: controller.into(),
        values: vec![format!("{x}")],
        status: CaseStatus::Completed,
        reason: String::new(),
        metrics,
        envelope: vec![0.0, x, 1.0 / 3.0, f64::NAN],
    }
}

/// Bit-for-bit equality, NaN equal to NaN (the journal keeps NaN as NaN; its payload is not
/// written anywhere).
fn same(a: &RunRecord, b: &RunRecord) -> bool {
    let eq = |x: &[f64], y: &[f64]| {
        x.len() == y.len()
            && x.iter()
                .zip(y)
                .all(|(p, q)| p.to_bits() == q.to_bits() || (p.is_nan() && q.is_nan()))
    };
    a.run == b.run
        && a.controller == b.controller
        && a.values == b.values
        && a.status == b.status
        && a.reason == b.reason
        && eq(&a.metrics, &b.metrics)
        && eq(&a.envelope, &b.envelope)
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        -1e3..1e3f64,
    ]
}

proptest! {
    #[test]
    fn a_record_reads_back_exactly(
        run in 0usize..1_000_000,
        controller in "\\PC{1,12}",
        values in prop::collection::vec("\\PC{0,8}", 0..4),
        reason in ".{0,40}",
        status in prop_oneof![Just(CaseStatus::Completed), Just(CaseStatus::Diverged), Just(CaseStatus::Invalid)],
        metrics in prop::collection::vec(any_f64(), RUN_METRICS.len()),
        envelope in prop::collection::vec(any_f64(), 0..50),
    ) {
        let r = RunRecord { run, controller, values, status, reason: format!("{reason}\nsecond \"line\""), metrics, envelope };
        let line = record_line(&r);
        prop_assert!(!line.contains('\n'), "one line: {}", line);
        let back = parse_record_line(&line).unwrap();
        prop_assert!(same(&r, &back), "{:?}\n{:?}", r, back);
    }
}

#[test]
fn a_torn_last_line_is_reported_and_cut_off() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("journal.jsonl");
    let mut j = Journal::create(&path, &header()).unwrap();
    j.append(&[record(2, "NTSTW", 0.1), record(2, "PD", 0.2)])
        .unwrap();
    j.append(&[record(3, "PD", 0.3)]).unwrap();
    drop(j);
    let whole = std::fs::read(&path).unwrap();
    // A write cut short: half of the next record, no end of line.
    let next = record_line(&record(4, "NTSTW", 0.4));
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .unwrap();
    f.write_all(&next.as_bytes()[..next.len() / 2]).unwrap();
    drop(f);

    let c = read_journal(&path).unwrap();
    assert_eq!(c.header, header());
    assert_eq!(c.records.len(), 3);
    assert!(same(&c.records[2], &record(3, "PD", 0.3)));
    assert_eq!(
        c.torn,
        Some(TornLine {
            line: 5,
            bytes: next.len() / 2
        })
    );
    assert_eq!(c.whole_len, whole.len() as u64);

    // Resuming cuts the torn line off; what follows is whole.
    let mut j = Journal::resume(&path, &c).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), whole);
    j.append(&[record(4, "NTSTW", 0.4)]).unwrap();
    let c = read_journal(&path).unwrap();
    assert_eq!(c.torn, None);
    assert_eq!(c.records.len(), 4);
    assert!(same(&c.records[3], &record(4, "NTSTW", 0.4)));

    // A last line that ends but does not parse (a block of zeros after a crash) is torn too.
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .unwrap();
    f.write_all(b"\0\0\0\0\n").unwrap();
    drop(f);
    let c = read_journal(&path).unwrap();
    assert_eq!(c.records.len(), 4);
    assert_eq!(c.torn, Some(TornLine { line: 6, bytes: 5 }));
}

#[test]
fn a_damaged_journal_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("journal.jsonl");
    let mut j = Journal::create(&path, &header()).unwrap();
    j.append(&[record(2, "NTSTW", 0.1)]).unwrap();
    let good = std::fs::read_to_string(&path).unwrap();

    let check = |text: String, want: &str| {
        std::fs::write(&path, text).unwrap();
        let err = read_journal(&path).unwrap_err().to_string();
        assert!(err.contains("journal.jsonl"), "{err}");
        assert!(err.contains(want), "{want:?} not in {err}");
    };
    // A bad line before the last one: damage, not a torn write.
    check(
        format!("{good}garbage\n{}\n", record_line(&record(3, "PD", 0.3))),
        "line 3: not a run record",
    );
    // A run twice.
    check(
        format!("{good}{}\n", record_line(&record(2, "NTSTW", 0.5))),
        "line 3: case 2 of NTSTW is already recorded at line 2",
    );
    // A case outside the header's slice, an unknown controller.
    check(
        format!("{good}{}\n", record_line(&record(6, "PD", 0.5))),
        "line 3: case 6 is outside the journal's cases 2..6",
    );
    check(
        format!("{good}{}\n", record_line(&record(3, "TSM", 0.5))),
        "line 3: unknown controller \"TSM\"",
    );
    // Not a journal at all.
    check("name = \"small\"\n".into(), "line 1: not the header");
    check(String::new(), "no header line");
}

#[test]
fn a_header_of_another_campaign_or_shard_does_not_match() {
    let h = header();
    assert_eq!(h.mismatch(&header()), None);
    let mut other = header();
    other.fingerprint = "fedcba9876543210".into();
    let why = h.mismatch(&other).unwrap();
    assert!(why.contains("another campaign"), "{why}");
    assert!(
        why.contains("0123456789abcdef") && why.contains("fedcba9876543210"),
        "{why}"
    );
    let mut shard = header();
    shard.cases = [0, 2];
    let why = h.mismatch(&shard).unwrap();
    assert!(
        why.contains("cases 2..6 of 8") && why.contains("0..2"),
        "{why}"
    );
    let mut ctl = header();
    ctl.controllers.pop();
    assert!(h.mismatch(&ctl).unwrap().contains("controllers"));
}
