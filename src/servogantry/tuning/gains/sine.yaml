format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-16T19:32:45+00:00'
scenario:
  name: sine
  sha256: b2983fd5afbfae230eb59b520d409686f162e63d655d204a65d17904efa55a49
budget:
  rms_u: 0.11986934132644932
  tv_u: 445.0596168016661
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 2148883.1913288753
      ki: 875758071.12341
      kd: 1240.7880212029781
    metrics:
      rms_error: 2.382171896961738e-08
      max_error: 1.2447664443297569e-06
      mean_abs_error: 1.3769877643974845e-08
      rms_error_steady: 1.9251625305353977e-08
      max_error_steady: 8.281098899480793e-08
      rms_u: 0.11346006709093803
      u_total_variation_per_s: 440.44347403644844
    feasible: true
    evaluations: 60
  smc:
    gains:
      lam: 691.6565599188405
      k1: 388.9923951238526
      phi: 0.005986169130213637
    metrics:
      rms_error: 1.9654666435016547e-06
      max_error: 2.8218385894590147e-06
      mean_abs_error: 1.9154493318799336e-06
      rms_error_steady: 1.9930636541528065e-06
      max_error_steady: 2.8218385894590147e-06
      rms_u: 0.11375086359556733
      u_total_variation_per_s: 444.98703271240254
    feasible: true
    evaluations: 60
  asmc:
    gains:
      surface: integral
      compensation: desired
      lam: 297.3143713466108
      k1: 755.6287389491531
      phi: 0.0012510239527522336
    metrics:
      rms_error: 1.9064647346627427e-08
      max_error: 9.927710221879077e-07
      mean_abs_error: 1.0590377328316669e-08
      rms_error_steady: 1.4765404136333822e-08
      max_error_steady: 7.541424671645303e-08
      rms_u: 0.11360713637096859
      u_total_variation_per_s: 444.5747356429474
    feasible: true
    evaluations: 240
  asmc-integral:
    gains:
      lam: 355.58985724145936
      k1: 631.7680252865143
      phi: 0.001411408659885336
    metrics:
      rms_error: 1.9198645116144937e-08
      max_error: 9.913597583717794e-07
      mean_abs_error: 1.0425607661893863e-08
      rms_error_steady: 1.4693770813150013e-08
      max_error_steady: 7.745477455646608e-08
      rms_u: 0.11352305654033468
      u_total_variation_per_s: 441.96560686889796
    feasible: true
    evaluations: 60
