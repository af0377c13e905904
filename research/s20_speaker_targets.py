"""S20: the five SPEECHart speakers calibrated with the default model's criteria (issue 26 item
4): for each speaker, which criteria give way and by how much, level by level. Postures only: no
VCV is run. Writes one targets file per speaker into --out-dir (the layout of data/targets.json)
and prints the shortfalls; a speaker whose levels 1-4 all hold is a candidate default anatomy."""
import argparse


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out-dir", default="research/data/s20", help="where the targets files go")
    ap.add_argument("speakers", nargs="*", help="speaker stems (default: all five: av cs f1 m1 ypm)")
    a = ap.parse_args(argv)

    from pathlib import Path

    from tongue_ti.studies.calibration import calibrate_speaker, format_shortfalls
    from tongue_ti.studies.speakers import speaker_files

    out = Path(a.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = speaker_files()
    for stem in a.speakers or sorted(files):
        doc = calibrate_speaker(files[stem], out / f"{stem}_targets.json", verbose=False)
        levels = doc["shortfalls"]["levels"]
        print(f"== {stem} ({doc['provenance']['seconds']:.0f} s) level shortfalls {levels}")
        print(format_shortfalls(doc), flush=True)


if __name__ == "__main__":
    main()
