format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-23T16:49:15+00:00'
scenario:
  name: flexible
  sha256: d8bba1a1de59b125b2dea5c9434f5474e61b728407355b8eab1a11b754c685d1
budget:
  rms_u: 0.11986870161308516
  tv_u: 444.98232779373365
  max_sensitivity_db: 6.0
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 5085.326248965648
      ki: 3.630399638553914
      kd: 37.88289089684739
    metrics:
      rms_error: 0.000194207000731311
      max_error: 0.00032916144615158065
      mean_abs_error: 0.0001835946509633399
      rms_error_steady: 0.00019617140757612265
      max_error_steady: 0.00032916144615158065
      rms_u: 0.09852705072262903
      u_total_variation_per_s: 9.81982324290555
      sensitivity_peak_db: 5.914142070971904
    feasible: true
    evaluations: 60
  smc:
    gains:
      lam: 251.32741228718353
      k1: 251.32741228718353
      phi: 0.0010000000000000002
    metrics:
      rms_error: 0.0005936886259433953
      max_error: 0.000915666472289443
      mean_abs_error: 0.0005333816367240582
      rms_error_steady: 0.0005953406973366449
      max_error_steady: 0.000915666472289443
      rms_u: 9.726398389491356
      u_total_variation_per_s: 11896.887530430478
      sensitivity_peak_db: .inf
    feasible: false
    evaluations: 49
  asmc:
    gains:
      surface: first-order
      lam: 251.32741228718353
      k1: 251.32741228718353
      phi: 0.0010000000000000002
    metrics:
      rms_error: 0.0005555602786465808
      max_error: 0.0011842104482112144
      mean_abs_error: 0.0004943445379250723
      rms_error_steady: 0.0005563874762768395
      max_error_steady: 0.0011842104482112144
      rms_u: 9.946780726053067
      u_total_variation_per_s: 12300.462585399799
      sensitivity_peak_db: .inf
    feasible: false
    evaluations: 196
  asmc-integral:
    gains:
      lam: 251.32741228718353
      k1: 251.32741228718353
      phi: 0.0010000000000000002
    metrics:
      rms_error: .inf
    feasible: false
    evaluations: 49
