format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-23T14:10:52+00:00'
scenario:
  name: sine
  sha256: ec4909248e86a7db15f5f823d43eb0141e0292f75c8ac83e7fe8cba0d5c40aff
budget:
  rms_u: 0.11986870161308516
  tv_u: 444.98232779373365
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 1996413.9117078392
      ki: 1031993018.9004855
      kd: 1234.670983489334
    metrics:
      rms_error: 2.3909912839421984e-08
      max_error: 1.2717225380126393e-06
      mean_abs_error: 1.3449352779027206e-08
      rms_error_steady: 1.847874708473544e-08
      max_error_steady: 9.251344639901629e-08
      rms_u: 0.11326592526845505
      u_total_variation_per_s: 433.9002449447729
    feasible: true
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
    feasible: true
    evaluations: 60
  asmc:
    gains:
      surface: integral
      compensation: desired
      lam: 319.4337435337673
      k1: 706.4641649569315
      phi: 0.0017705834473718133
    metrics:
      rms_error: 1.9074149463831083e-08
      max_error: 9.936971505642914e-07
      mean_abs_error: 1.0485161929214791e-08
      rms_error_steady: 1.4620284291847378e-08
      max_error_steady: 7.569405863130235e-08
      rms_u: 0.11356086998028683
      u_total_variation_per_s: 442.758483782686
    feasible: true
    evaluations: 240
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
    feasible: true
    evaluations: 60
