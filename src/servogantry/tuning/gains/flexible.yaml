format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-25T06:00:18+00:00'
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
      sensitivity_peak_db: 5.913310780229338
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
  smc:
    gains:
      lam: 16.752350957327245
      k1: 4.298343845369482
      phi: 0.1611443398517451
    metrics:
      rms_error: 0.0007025422881047479
      max_error: 0.001001340199809015
      mean_abs_error: 0.0006324238757082712
      rms_error_steady: 0.0007029802585324493
      max_error_steady: 0.001001340199809015
      rms_u: 0.04084418051582234
      u_total_variation_per_s: 1.9216681184471363
      sensitivity_peak_db: 5.9808224916007635
    feasible: false
    status: UNSTABLE
    reasons:
    - "steady max|e| 1001 \xB5m is 1 x the reference's amplitude 1000 \xB5m (limit\
      \ 0.5 x)"
    evaluations: 60
  asmc:
    gains:
      lam: 3.9269908169872405
      k1: 3.9269908169872405
      phi: 0.06400000000000004
    metrics:
      rms_error: 0.0011624533708150097
      max_error: 0.0029019605754112194
      mean_abs_error: 0.0009432683756286424
      rms_error_steady: 0.0011887776502857458
      max_error_steady: 0.0029019605754112194
      rms_u: 9.954449910255859
      u_total_variation_per_s: 12095.251563937996
      sensitivity_peak_db: .inf
    feasible: false
    status: UNSTABLE
    reasons:
    - "steady max|e| 2902 \xB5m is 2.9 x the reference's amplitude 1000 \xB5m (limit\
      \ 0.5 x)"
    - command at the clip in 99.2 % of the steady window (limit 5 %)
    evaluations: 44
  asmc-integral:
    gains:
      lam: 3.9269908169872405
      k1: 3.9269908169872405
      phi: 0.06400000000000004
    metrics:
      rms_error: 0.0004965919178817571
      max_error: 0.0021589267355139018
      mean_abs_error: 0.0003733693016573741
      rms_error_steady: 0.000499329722693749
      max_error_steady: 0.002100710699261638
      rms_u: 9.785328161695714
      u_total_variation_per_s: 3630.014460617316
      sensitivity_peak_db: .inf
    feasible: false
    status: UNSTABLE
    reasons:
    - "steady max|e| 2101 \xB5m is 2.1 x the reference's amplitude 1000 \xB5m (limit\
      \ 0.5 x)"
    - command at the clip in 94.7 % of the steady window (limit 5 %)
    evaluations: 44
