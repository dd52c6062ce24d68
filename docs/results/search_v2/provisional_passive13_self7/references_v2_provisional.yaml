# The spastic patient's (v2) searched references (controllers/references.py), written by
# `bilateral-bench search-references --patient v2` (benchmarks/spastic_search.py: the search
# space, the training patients and the CMA-ES budget are described there). Do not edit by hand.
search:
  command: bilateral-bench search-references --patient v2
  commit: 83a636c
  optimiser: CMA-ES (cma package), maximising the mean training score
  budgets:
    best_fixed:
      popsize: 8
      generations: 20
      sigma0: 0.3
      seed: 1
    oracle:
      popsize: 12
      generations: 7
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
    passive:
      best_fixed:
        training_score: -0.47633
        evaluations: 160
        wall_s: 10775.5
        generations: 20
        stop: {}
        convergence:
        - generation: 1
          best: -1.051693
          mean: -1.467974
          sigma: 0.285121
          best_so_far: -1.051693
        - generation: 2
          best: -0.784821
          mean: -1.14995
          sigma: 0.301931
          best_so_far: -0.784821
        - generation: 3
          best: -0.788944
          mean: -1.056735
          sigma: 0.307786
          best_so_far: -0.784821
        - generation: 4
          best: -0.579448
          mean: -0.959022
          sigma: 0.325986
          best_so_far: -0.579448
        - generation: 5
          best: -0.539068
          mean: -0.77702
          sigma: 0.32524
          best_so_far: -0.539068
        - generation: 6
          best: -0.557938
          mean: -0.689033
          sigma: 0.323833
          best_so_far: -0.539068
        - generation: 7
          best: -0.638581
          mean: -0.780952
          sigma: 0.289713
          best_so_far: -0.539068
        - generation: 8
          best: -0.52579
          mean: -0.663071
          sigma: 0.273068
          best_so_far: -0.52579
        - generation: 9
          best: -0.588845
          mean: -0.710137
          sigma: 0.270196
          best_so_far: -0.52579
        - generation: 10
          best: -0.523975
          mean: -0.650661
          sigma: 0.234129
          best_so_far: -0.523975
        - generation: 11
          best: -0.618292
          mean: -0.691501
          sigma: 0.216094
          best_so_far: -0.523975
        - generation: 12
          best: -0.494356
          mean: -0.622121
          sigma: 0.205483
          best_so_far: -0.494356
        - generation: 13
          best: -0.497783
          mean: -0.622647
          sigma: 0.191948
          best_so_far: -0.494356
        - generation: 14
          best: -0.493144
          mean: -0.565136
          sigma: 0.198163
          best_so_far: -0.493144
        - generation: 15
          best: -0.505053
          mean: -0.590822
          sigma: 0.200299
          best_so_far: -0.493144
        - generation: 16
          best: -0.499118
          mean: -0.574733
          sigma: 0.187743
          best_so_far: -0.493144
        - generation: 17
          best: -0.504911
          mean: -0.594834
          sigma: 0.169197
          best_so_far: -0.493144
        - generation: 18
          best: -0.500309
          mean: -0.548429
          sigma: 0.17076
          best_so_far: -0.493144
        - generation: 19
          best: -0.48654
          mean: -0.528805
          sigma: 0.171868
          best_so_far: -0.48654
        - generation: 20
          best: -0.47633
          mean: -0.569156
          sigma: 0.164643
          best_so_far: -0.47633
      oracle:
        training_score: -0.430123
        evaluations: 157
        wall_s: 19057.5
        generations: 13
        stop: {}
        convergence:
        - generation: 1
          best: -0.47663
          mean: -0.696453
          sigma: 0.276475
          best_so_far: -0.47633
        - generation: 2
          best: -0.44164
          mean: -0.640326
          sigma: 0.264571
          best_so_far: -0.44164
        - generation: 3
          best: -0.517019
          mean: -0.643776
          sigma: 0.268188
          best_so_far: -0.44164
        - generation: 4
          best: -0.497459
          mean: -0.588865
          sigma: 0.265816
          best_so_far: -0.44164
        - generation: 5
          best: -0.467162
          mean: -0.599432
          sigma: 0.257671
          best_so_far: -0.44164
        - generation: 6
          best: -0.472667
          mean: -0.554269
          sigma: 0.256868
          best_so_far: -0.44164
        - generation: 7
          best: -0.476002
          mean: -0.546533
          sigma: 0.251059
          best_so_far: -0.44164
        - generation: 8
          best: -0.459476
          mean: -0.516629
          sigma: 0.237615
          best_so_far: -0.44164
        - generation: 9
          best: -0.431277
          mean: -0.549811
          sigma: 0.240832
          best_so_far: -0.431277
        - generation: 10
          best: -0.466674
          mean: -0.517745
          sigma: 0.227114
          best_so_far: -0.431277
        - generation: 11
          best: -0.441291
          mean: -0.552234
          sigma: 0.20571
          best_so_far: -0.431277
        - generation: 12
          best: -0.440514
          mean: -0.515187
          sigma: 0.196366
          best_so_far: -0.431277
        - generation: 13
          best: -0.430123
          mean: -0.500556
          sigma: 0.18885
          best_so_far: -0.430123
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
    self:
      best_fixed:
        training_score: -0.820387
        evaluations: 160
        wall_s: 5478.3
        generations: 20
        stop: {}
        convergence:
        - generation: 1
          best: -1.906756
          mean: -2.118884
          sigma: 0.251211
          best_so_far: -1.906756
        - generation: 2
          best: -1.749277
          mean: -2.162282
          sigma: 0.218102
          best_so_far: -1.749277
        - generation: 3
          best: -1.638627
          mean: -1.901268
          sigma: 0.225756
          best_so_far: -1.638627
        - generation: 4
          best: -1.483241
          mean: -1.739846
          sigma: 0.239705
          best_so_far: -1.483241
        - generation: 5
          best: -1.312072
          mean: -1.549808
          sigma: 0.26881
          best_so_far: -1.312072
        - generation: 6
          best: -1.178584
          mean: -1.406755
          sigma: 0.277314
          best_so_far: -1.178584
        - generation: 7
          best: -0.938212
          mean: -1.321968
          sigma: 0.335991
          best_so_far: -0.938212
        - generation: 8
          best: -0.925805
          mean: -1.105829
          sigma: 0.365454
          best_so_far: -0.925805
        - generation: 9
          best: -0.856121
          mean: -0.969717
          sigma: 0.419015
          best_so_far: -0.856121
        - generation: 10
          best: -0.824895
          mean: -1.019359
          sigma: 0.436673
          best_so_far: -0.824895
        - generation: 11
          best: -0.857951
          mean: -1.050728
          sigma: 0.404984
          best_so_far: -0.824895
        - generation: 12
          best: -0.855467
          mean: -1.020154
          sigma: 0.339967
          best_so_far: -0.824895
        - generation: 13
          best: -0.846726
          mean: -0.939274
          sigma: 0.337491
          best_so_far: -0.824895
        - generation: 14
          best: -0.828104
          mean: -0.891229
          sigma: 0.327499
          best_so_far: -0.824895
        - generation: 15
          best: -0.827792
          mean: -0.919425
          sigma: 0.300471
          best_so_far: -0.824895
        - generation: 16
          best: -0.822474
          mean: -0.856107
          sigma: 0.281896
          best_so_far: -0.822474
        - generation: 17
          best: -0.829601
          mean: -0.84392
          sigma: 0.233803
          best_so_far: -0.822474
        - generation: 18
          best: -0.820387
          mean: -0.879406
          sigma: 0.219192
          best_so_far: -0.820387
        - generation: 19
          best: -0.82894
          mean: -0.844916
          sigma: 0.181987
          best_so_far: -0.820387
        - generation: 20
          best: -0.821578
          mean: -0.835207
          sigma: 0.156189
          best_so_far: -0.820387
      oracle:
        training_score: -0.796171
        evaluations: 85
        wall_s: 10584.7
        generations: 7
        stop: {}
        convergence:
        - generation: 1
          best: -0.809875
          mean: -0.84452
          sigma: 0.28775
          best_so_far: -0.809875
        - generation: 2
          best: -0.809359
          mean: -0.82926
          sigma: 0.278005
          best_so_far: -0.809359
        - generation: 3
          best: -0.804038
          mean: -0.822836
          sigma: 0.283721
          best_so_far: -0.804038
        - generation: 4
          best: -0.802006
          mean: -0.814024
          sigma: 0.288546
          best_so_far: -0.802006
        - generation: 5
          best: -0.796171
          mean: -0.809053
          sigma: 0.298425
          best_so_far: -0.796171
        - generation: 6
          best: -0.799167
          mean: -0.807444
          sigma: 0.303718
          best_so_far: -0.796171
        - generation: 7
          best: -0.809967
          mean: -0.820481
          sigma: 0.308558
          best_so_far: -0.796171
        master_initial_step: 0.166667
families:
  passive:
    best_fixed:
      master:
        horizontal:
          damping: 0.6508
          stiffness: 0.4816
        vertical:
          damping: 0.9939
          stiffness: 0.7466
      slave:
        horizontal:
          damping: 0.1414
          stiffness: 0.9998
        vertical:
          damping: -0.1249
          stiffness: 0.5987
    oracle:
      master:
        phases:
          rest:
            horizontal:
              damping: 0.7618
              stiffness: 0.8304
            vertical:
              damping: 0.8579
              stiffness: 0.8831
        features: {}
      slave:
        phases:
          rest:
            horizontal:
              damping: -0.0551
              stiffness: 0.9915
            vertical:
              damping: -0.5795
              stiffness: 0.9226
        features:
          spasm:
            damping: -0.7143
            stiffness: -0.3255
          reflex:
            damping: 0.2602
            stiffness: 0.2203
          end_range:
            damping: 0.4663
            stiffness: -0.6625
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
  self:
    best_fixed:
      master:
        horizontal:
          damping: -0.9896
          stiffness: 0.0
        vertical:
          damping: -0.9999
          stiffness: 0.0
      slave:
        horizontal:
          damping: -0.6894
          stiffness: 0.0
        vertical:
          damping: 0.0883
          stiffness: 0.0
    oracle:
      master:
        phases:
          move:
            horizontal:
              damping: -0.9971
              stiffness: 0.0
            vertical:
              damping: -0.9986
              stiffness: 0.0
          hold:
            horizontal:
              damping: -0.9884
              stiffness: 0.0
            vertical:
              damping: -0.995
              stiffness: 0.0
        features: {}
      slave:
        phases:
          move:
            horizontal:
              damping: -0.8493
              stiffness: 0.0
            vertical:
              damping: 0.0999
              stiffness: 0.0
          hold:
            horizontal:
              damping: -0.1769
              stiffness: 0.0
            vertical:
              damping: 0.3294
              stiffness: 0.0
        features:
          spasm:
            damping: 0.1296
            stiffness: 0.0
          reflex:
            damping: -0.3161
            stiffness: 0.0
          end_range:
            damping: 0.6172
            stiffness: 0.0
          slack:
            damping: 0.2469
            stiffness: 0.0
        stages:
          '5':
            horizontal:
              damping: 1.1316
              stiffness: 0.0
            vertical:
              damping: 0.8928
              stiffness: 0.0
          '6':
            horizontal:
              damping: -0.0834
              stiffness: 0.0
            vertical:
              damping: -0.6484
              stiffness: 0.0
          '7':
            horizontal:
              damping: -0.3967
              stiffness: 0.0
            vertical:
              damping: -0.1317
              stiffness: 0.0
