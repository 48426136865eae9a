from sim.bench import run


def test_bench_runs_a_small_job_with_faults():
    r = run(layers=5, faults="checksum:0.2,busy:0.1", seed=2, exposure_ms=1000)
    assert r["exposures"] == 5 and r["virtual_s"] > 5
