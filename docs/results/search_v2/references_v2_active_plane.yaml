# The spastic patient's (v2) searched references (controllers/references.py), written by
# `bilateral-bench search-references --patient v2` (benchmarks/spastic_search.py: the search
# space, the training patients and the CMA-ES budget are described there). Do not edit by hand.
search:
  command: bilateral-bench search-references --patient v2
  commit: 5946ffc
  optimiser: CMA-ES (cma package), maximising the mean training score
  budgets:
    best_fixed:
      popsize: 8
      generations: 20
      sigma0: 0.3
      seed: 1
    oracle:
      popsize: 12
      generations: 30
      sigma0: 0.3
      seed: 1
  subjects:
  - S1
  - S2
  - S3
  - S4
  - S5
  - S6
  - S7
  stages:
  - 5
  - 6
  - 7
  seeds:
  - 1000
  - 1001
  episodes_per_evaluation: 42
  families:
    active:
      best_fixed:
        training_score: -0.746368
        evaluations: 160
        wall_s: 13343.2
        generations: 20
        stop: {}
        convergence:
        - generation: 1
          best: -1.034187
          mean: -1.164999
          sigma: 0.290359
          best_so_far: -1.034187
        - generation: 2
          best: -0.991912
          mean: -1.105007
          sigma: 0.283822
          best_so_far: -0.991912
        - generation: 3
          best: -0.943393
          mean: -1.04507
          sigma: 0.274318
          best_so_far: -0.943393
        - generation: 4
          best: -0.918748
          mean: -1.031394
          sigma: 0.272526
          best_so_far: -0.918748
        - generation: 5
          best: -0.859662
          mean: -1.051043
          sigma: 0.270947
          best_so_far: -0.859662
        - generation: 6
          best: -0.883281
          mean: -0.985291
          sigma: 0.251744
          best_so_far: -0.859662
        - generation: 7
          best: -0.792779
          mean: -0.920295
          sigma: 0.269944
          best_so_far: -0.792779
        - generation: 8
          best: -0.800513
          mean: -0.962116
          sigma: 0.267173
          best_so_far: -0.792779
        - generation: 9
          best: -0.897285
          mean: -0.958294
          sigma: 0.265106
          best_so_far: -0.792779
        - generation: 10
          best: -0.824148
          mean: -0.884283
          sigma: 0.263089
          best_so_far: -0.792779
        - generation: 11
          best: -0.806202
          mean: -0.930469
          sigma: 0.252168
          best_so_far: -0.792779
        - generation: 12
          best: -0.814176
          mean: -0.951392
          sigma: 0.234889
          best_so_far: -0.792779
        - generation: 13
          best: -0.832779
          mean: -0.918829
          sigma: 0.208136
          best_so_far: -0.792779
        - generation: 14
          best: -0.760968
          mean: -0.866539
          sigma: 0.206229
          best_so_far: -0.760968
        - generation: 15
          best: -0.766384
          mean: -0.841279
          sigma: 0.19407
          best_so_far: -0.760968
        - generation: 16
          best: -0.795716
          mean: -0.834658
          sigma: 0.17793
          best_so_far: -0.760968
        - generation: 17
          best: -0.805006
          mean: -0.853729
          sigma: 0.171121
          best_so_far: -0.760968
        - generation: 18
          best: -0.781696
          mean: -0.831625
          sigma: 0.167921
          best_so_far: -0.760968
        - generation: 19
          best: -0.746368
          mean: -0.829841
          sigma: 0.152754
          best_so_far: -0.746368
        - generation: 20
          best: -0.761363
          mean: -0.794547
          sigma: 0.148591
          best_so_far: -0.746368
      oracle:
        training_score: -0.627868
        evaluations: 361
        wall_s: 12703.1
        generations: 30
        stop: {}
        convergence:
        - generation: 1
          best: -0.965101
          mean: -1.103742
          sigma: 0.277865
          best_so_far: -0.746368
        - generation: 2
          best: -0.916671
          mean: -1.02517
          sigma: 0.269331
          best_so_far: -0.746368
        - generation: 3
          best: -0.730985
          mean: -0.970558
          sigma: 0.26338
          best_so_far: -0.730985
        - generation: 4
          best: -0.732284
          mean: -1.006536
          sigma: 0.252612
          best_so_far: -0.730985
        - generation: 5
          best: -0.713205
          mean: -0.916846
          sigma: 0.251372
          best_so_far: -0.713205
        - generation: 6
          best: -0.670247
          mean: -0.856287
          sigma: 0.249511
          best_so_far: -0.670247
        - generation: 7
          best: -0.702929
          mean: -0.785577
          sigma: 0.247582
          best_so_far: -0.670247
        - generation: 8
          best: -0.698523
          mean: -0.792914
          sigma: 0.246536
          best_so_far: -0.670247
        - generation: 9
          best: -0.72573
          mean: -0.797043
          sigma: 0.241001
          best_so_far: -0.670247
        - generation: 10
          best: -0.6882
          mean: -0.780143
          sigma: 0.23191
          best_so_far: -0.670247
        - generation: 11
          best: -0.720363
          mean: -0.809392
          sigma: 0.226576
          best_so_far: -0.670247
        - generation: 12
          best: -0.710268
          mean: -0.858894
          sigma: 0.221335
          best_so_far: -0.670247
        - generation: 13
          best: -0.673914
          mean: -0.80126
          sigma: 0.217168
          best_so_far: -0.670247
        - generation: 14
          best: -0.707108
          mean: -0.808245
          sigma: 0.210393
          best_so_far: -0.670247
        - generation: 15
          best: -0.70179
          mean: -0.799726
          sigma: 0.203314
          best_so_far: -0.670247
        - generation: 16
          best: -0.673638
          mean: -0.76941
          sigma: 0.194574
          best_so_far: -0.670247
        - generation: 17
          best: -0.663042
          mean: -0.742862
          sigma: 0.187232
          best_so_far: -0.663042
        - generation: 18
          best: -0.63635
          mean: -0.705599
          sigma: 0.179076
          best_so_far: -0.63635
        - generation: 19
          best: -0.652524
          mean: -0.706029
          sigma: 0.175439
          best_so_far: -0.63635
        - generation: 20
          best: -0.636614
          mean: -0.695958
          sigma: 0.174362
          best_so_far: -0.63635
        - generation: 21
          best: -0.631251
          mean: -0.706711
          sigma: 0.175148
          best_so_far: -0.631251
        - generation: 22
          best: -0.644563
          mean: -0.745678
          sigma: 0.177644
          best_so_far: -0.631251
        - generation: 23
          best: -0.643297
          mean: -0.695324
          sigma: 0.177682
          best_so_far: -0.631251
        - generation: 24
          best: -0.653978
          mean: -0.68748
          sigma: 0.179295
          best_so_far: -0.631251
        - generation: 25
          best: -0.630019
          mean: -0.677544
          sigma: 0.18131
          best_so_far: -0.630019
        - generation: 26
          best: -0.648198
          mean: -0.679293
          sigma: 0.183142
          best_so_far: -0.630019
        - generation: 27
          best: -0.635865
          mean: -0.718424
          sigma: 0.184391
          best_so_far: -0.630019
        - generation: 28
          best: -0.641916
          mean: -0.748278
          sigma: 0.18478
          best_so_far: -0.630019
        - generation: 29
          best: -0.630071
          mean: -0.719109
          sigma: 0.180955
          best_so_far: -0.630019
        - generation: 30
          best: -0.627868
          mean: -0.663065
          sigma: 0.178162
          best_so_far: -0.627868
families:
  active:
    best_fixed:
      master:
        horizontal:
          damping: -0.841
          stiffness: -0.0035
        vertical:
          damping: 0.2225
          stiffness: 0.4618
      slave:
        horizontal:
          damping: 0.7296
          stiffness: 0.8643
        vertical:
          damping: -0.2442
          stiffness: 0.4961
    oracle:
      master:
        phases:
          rest:
            horizontal:
              damping: -0.3176
              stiffness: 0.4745
            vertical:
              damping: 0.2579
              stiffness: 0.8259
          move:
            horizontal:
              damping: -0.9936
              stiffness: -0.2983
            vertical:
              damping: 0.3917
              stiffness: 0.6892
          hold:
            horizontal:
              damping: -0.9972
              stiffness: -0.6434
            vertical:
              damping: 0.2245
              stiffness: -0.0961
        features: {}
      slave:
        phases:
          rest:
            horizontal:
              damping: 0.6442
              stiffness: 0.9931
            vertical:
              damping: 0.1112
              stiffness: 0.734
          move:
            horizontal:
              damping: 0.9312
              stiffness: 0.7663
            vertical:
              damping: -0.1453
              stiffness: 0.9421
          hold:
            horizontal:
              damping: 0.7286
              stiffness: 0.3983
            vertical:
              damping: -0.4543
              stiffness: 0.9959
        features:
          spasm:
            damping: -0.2737
            stiffness: -0.0715
          reflex:
            damping: 0.4568
            stiffness: 0.2482
          end_range:
            damping: -0.2282
            stiffness: -0.8046
          slack:
            damping: 0.7754
            stiffness: 0.1096
