format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-25T06:01:38+00:00'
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
      sensitivity_peak_db: 5.729930771620043
    feasible: true
    status: OK
    reasons: []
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
      sensitivity_peak_db: 5.947643770059578
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
  asmc:
    gains:
      lam: 3.9269908169872405
      k1: 3.9269908169872405
      phi: 0.06400000000000004
    metrics:
      rms_error: 0.000801626320397355
      max_error: 0.0020267396185486954
      mean_abs_error: 0.00064930839734838
      rms_error_steady: 0.0008223143098343358
      max_error_steady: 0.0020267396185486954
      rms_u: 9.90625318431884
      u_total_variation_per_s: 11636.78276984066
      sensitivity_peak_db: .inf
    feasible: false
    status: UNSTABLE
    reasons:
    - "steady max|e| 2027 \xB5m is 2.03 x the reference's amplitude 1000 \xB5m (limit\
      \ 0.5 x)"
    - command at the clip in 99.2 % of the steady window (limit 5 %)
    evaluations: 44
  asmc-integral:
    gains:
      lam: 3.9269908169872405
      k1: 3.9269908169872405
      phi: 0.06400000000000004
    metrics:
      rms_error: 0.00043425905300017585
      max_error: 0.0023114653432840864
      mean_abs_error: 0.0002832338173839287
      rms_error_steady: 0.00044188173030478613
      max_error_steady: 0.0023114653432840864
      rms_u: 9.66814421342458
      u_total_variation_per_s: 4938.324615778919
      sensitivity_peak_db: .inf
    feasible: false
    status: UNSTABLE
    reasons:
    - "steady max|e| 2311 \xB5m is 2.31 x the reference's amplitude 1000 \xB5m (limit\
      \ 0.5 x)"
    - command at the clip in 90.8 % of the steady window (limit 5 %)
    evaluations: 44
