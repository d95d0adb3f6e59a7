format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-16T19:33:42+00:00'
scenario:
  name: point-to-point
  sha256: ce88f9999279ab911e203246193bcde5a32d239fef54162cdd959d07cdd43cbd
budget:
  rms_u: 0.11064894327900235
  tv_u: 447.5981210325305
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 6971625.814406069
      ki: 1597424027.7482848
      kd: 2097.2450146343335
    metrics:
      rms_error: 2.6348662340462198e-08
      max_error: 1.373946512568669e-07
      mean_abs_error: 2.1468569765411198e-08
      rms_error_steady: 2.5639688365355677e-08
      max_error_steady: 5.5413575614184605e-08
      rms_u: 0.1040246265771127
      u_total_variation_per_s: 251.3232183843271
    feasible: true
    evaluations: 60
  smc:
    gains:
      lam: 671.0437052925247
      k1: 477.9414354561723
      phi: 0.015118812042235587
    metrics:
      rms_error: 1.5341205217374314e-06
      max_error: 2.3895940749838612e-06
      mean_abs_error: 1.3490737681196185e-06
      rms_error_steady: 1.187763364984951e-06
      max_error_steady: 2.0535778240314454e-06
      rms_u: 0.10307268434021176
      u_total_variation_per_s: 444.9698416151407
    feasible: true
    evaluations: 60
  asmc:
    gains:
      surface: integral
      lam: 538.6782773401702
      k1: 2359.732613923216
      phi: 0.004283986603564948
    metrics:
      rms_error: 2.6101337457399623e-08
      max_error: 6.168810963219293e-08
      mean_abs_error: 2.2248673429927905e-08
      rms_error_steady: 2.6031796630284848e-08
      max_error_steady: 5.352997140775462e-08
      rms_u: 0.10882210960122339
      u_total_variation_per_s: 300.9360516543336
    feasible: true
    evaluations: 240
  asmc-integral:
    gains:
      lam: 788.9123181488684
      k1: 1811.2909292085124
      phi: 0.023838872289140677
    metrics:
      rms_error: 2.6389479384998484e-08
      max_error: 6.923920277748796e-08
      mean_abs_error: 2.2407278204166594e-08
      rms_error_steady: 2.747480867711805e-08
      max_error_steady: 5.501816735574577e-08
      rms_u: 0.1097425946395249
      u_total_variation_per_s: 360.4990667598054
    feasible: true
    evaluations: 60
