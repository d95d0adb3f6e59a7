format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-23T16:49:04+00:00'
scenario:
  name: flexible-notch
  sha256: e2b2605203d275763d049ffa44a57babe6aa4aab0b3f2cf6f804ed1e7ad077dd
budget:
  rms_u: 0.11983209191136016
  tv_u: 437.5231485758892
  max_sensitivity_db: 6.0
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 170648.53986322365
      ki: 27616147.624512278
      kd: 430.17529763386
    metrics:
      rms_error: 3.8502327320809816e-07
      max_error: 5.475557533352937e-06
      mean_abs_error: 1.7281120494915685e-07
      rms_error_steady: 3.62795055171567e-07
      max_error_steady: 1.8467472130746267e-06
      rms_u: 0.10778058627190105
      u_total_variation_per_s: 123.96491122132538
      sensitivity_peak_db: 5.739705495961124
    feasible: true
    evaluations: 60
  smc:
    gains:
      lam: 272.78899034716284
      k1: 77.36138889149827
      phi: 0.019787221990114432
    metrics:
      rms_error: 1.8632900781718744e-05
      max_error: 2.7395383682965652e-05
      mean_abs_error: 1.8054553692397694e-05
      rms_error_steady: 1.8909254983876357e-05
      max_error_steady: 2.7395383682965652e-05
      rms_u: 0.10729484522243903
      u_total_variation_per_s: 130.4205994431799
      sensitivity_peak_db: 5.948261507324391
    feasible: true
    evaluations: 60
  asmc:
    gains:
      surface: first-order
      lam: 251.32741228718353
      k1: 251.32741228718353
      phi: 0.0010000000000000002
    metrics:
      rms_error: 0.0006032011371200312
      max_error: 0.0011892983756970612
      mean_abs_error: 0.0004959419987720846
      rms_error_steady: 0.000604418018603022
      max_error_steady: 0.0011621615705192023
      rms_u: 9.984673758510356
      u_total_variation_per_s: 11756.583041749025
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
