format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-25T05:58:06+00:00'
scenario:
  name: sine
  sha256: ec4909248e86a7db15f5f823d43eb0141e0292f75c8ac83e7fe8cba0d5c40aff
budget:
  rms_u: 0.11986870161308516
  tv_u: 444.98232779373365
  max_sensitivity_db: 6.0
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 1612963.3467141087
      ki: 675727443.6085426
      kd: 1321.0663823928185
    metrics:
      rms_error: 2.555455551000015e-08
      max_error: 1.2937483127251482e-06
      mean_abs_error: 1.3766751761151456e-08
      rms_error_steady: 2.0298510330229874e-08
      max_error_steady: 8.967718636209918e-08
      rms_u: 0.1136264449646535
      u_total_variation_per_s: 444.63890591987285
      sensitivity_peak_db: 4.225390939813747
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
  smc:
    gains:
      lam: 699.3184352055001
      k1: 404.1274244093185
      phi: 0.006461632207560947
    metrics:
      rms_error: 1.9688447665668294e-06
      max_error: 2.8283786731679843e-06
      mean_abs_error: 1.9187225394177067e-06
      rms_error_steady: 1.996504604931503e-06
      max_error_steady: 2.8283786731679843e-06
      rms_u: 0.11372707431785277
      u_total_variation_per_s: 444.24479251092805
      sensitivity_peak_db: 1.56772714270448
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
  asmc:
    gains:
      lam: 919.6632991035515
      k1: 331.4231743882309
      phi: 0.0019060108753709657
    metrics:
      rms_error: 4.176353537687214e-08
      max_error: 1.249044105988764e-06
      mean_abs_error: 2.986923707970215e-08
      rms_error_steady: 3.933486378926074e-08
      max_error_steady: 1.4450800773943518e-07
      rms_u: 0.11361960286425628
      u_total_variation_per_s: 444.3932167071865
      sensitivity_peak_db: 5.977305504015671
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
  asmc-integral:
    gains:
      lam: 317.46196238280146
      k1: 715.0549224307521
      phi: 0.0014916370317913739
    metrics:
      rms_error: 1.9189986840122496e-08
      max_error: 9.908443650822945e-07
      mean_abs_error: 1.0552368109603943e-08
      rms_error_steady: 1.4797157750537783e-08
      max_error_steady: 7.69933044307905e-08
      rms_u: 0.1135936438325091
      u_total_variation_per_s: 443.75543694757005
      sensitivity_peak_db: 3.0650906449579884
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
