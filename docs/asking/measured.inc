Measured
--------

N = 1000, M = 100, K = 20, 10 test states, beta = 20, the paper's costs, seed 0, the changing-state condition; runs per setting as in the tables (4 runs of each setting (runs 0-3), 3 of the conditional batch and of the weighted agents under the skipping teacher: the paper's 10 did not fit on two cores shared with three other engineers; both domains ran side by side for 55 minutes of wall time). ``benchmarks/bench_asking.py`` makes the records (``results/asking/DOMAIN/units.jsonl``), ``benchmarks/asking_report.py`` these tables and figures; ``results/asking/summary.md`` holds every column.

.. image:: /asking/stopping.png
   :width: 100%

**(a) Stopping by value.** The cost-weighted INQUIRE with the rule ``value=X`` against the same runs without it (a stopped run is the first part of its unstopped run: the same draws).

.. list-table:: (a) linear system (changing state)
   :header-rows: 1

   * - setting
     - runs
     - questions
     - cost spent (sd)
     - final distance (sd)
     - cost AUC 0..200
   * - fixed K = 20
     - 4
     - 20.0
     - 210 (0)
     - 0.053 (0.015)
     - 29.8
   * - value < 0.02
     - 4
     - 6.5
     - 75 (9)
     - 0.137 (0.038)
     - 35.6
   * - value < 0.01
     - 4
     - 9.8
     - 108 (4)
     - 0.103 (0.028)
     - 32.2
   * - value < 0.005
     - 4
     - 12.2
     - 132 (8)
     - 0.083 (0.012)
     - 30.7

.. list-table:: (a) pizza (changing state)
   :header-rows: 1

   * - setting
     - runs
     - questions
     - cost spent (sd)
     - final distance (sd)
     - cost AUC 0..200
   * - fixed K = 20
     - 4
     - 20.0
     - 175 (6)
     - 0.020 (0.011)
     - 23.4
   * - value < 0.02
     - 4
     - 9.2
     - 86 (20)
     - 0.047 (0.026)
     - 24.8
   * - value < 0.01
     - 4
     - 11.8
     - 106 (20)
     - 0.049 (0.010)
     - 25.2
   * - value < 0.005
     - 4
     - 12.5
     - 112 (16)
     - 0.045 (0.013)
     - 24.8

.. image:: /asking/answers.png
   :width: 100%

**(b) A teacher who declines.** Noisy teacher ``correction.skip=0.6,demonstration.skip=0.3`` (otherwise the oracle); a skipped question costs its cost.

.. list-table:: (b) linear system (changing state)
   :header-rows: 1

   * - agent
     - runs
     - skips (their cost)
     - cost spent
     - final distance (sd)
     - cost AUC 0..200
     - cost AUC 0..300
     - questions by type
   * - INQUIRE weighted
     - 3
     - 0.0 (0)
     - 210
     - 0.054 (0.017)
     - 29.8
     - 35.2
     - demonstration 1.0, preference 19.0
   * - weighted + answer model
     - 3
     - 0.0 (0)
     - 210
     - 0.054 (0.017)
     - 29.8
     - 35.2
     - demonstration 1.0, preference 19.0
   * - INQUIRE
     - 4
     - 0.8 (15)
     - 218
     - 0.072 (0.013)
     - 36.7
     - 43.9
     - demonstration 1.8, preference 18.2
   * - INQUIRE + answer model
     - 4
     - 0.8 (15)
     - 218
     - 0.072 (0.013)
     - 36.7
     - 43.9
     - demonstration 1.8, preference 18.2

.. list-table:: (b) pizza (changing state)
   :header-rows: 1

   * - agent
     - runs
     - skips (their cost)
     - cost spent
     - final distance (sd)
     - cost AUC 0..200
     - cost AUC 0..300
     - questions by type
   * - INQUIRE weighted
     - 3
     - 0.0 (0)
     - 175
     - 0.018 (0.012)
     - 24.4
     - 26.2
     - binary 7.0, demonstration 1.0, preference 12.0
   * - weighted + answer model
     - 3
     - 0.0 (0)
     - 175
     - 0.018 (0.012)
     - 24.4
     - 26.2
     - binary 7.0, demonstration 1.0, preference 12.0
   * - INQUIRE
     - 4
     - 1.0 (20)
     - 235
     - 0.024 (0.015)
     - 36.7
     - 39.3
     - demonstration 3.5, preference 16.5
   * - INQUIRE + answer model
     - 4
     - 0.8 (15)
     - 220
     - 0.016 (0.010)
     - 36.1
     - 37.9
     - demonstration 2.0, preference 18.0

.. image:: /asking/batches.png
   :width: 100%

**(c) Batches.** The cost-weighted INQUIRE asking B = 5 questions per update against B = 1; distance after 5, 10, 15 and 20 answers (each a batch's end), and wall time per run (selection + updates, seconds, on a machine shared with other jobs).

.. list-table:: (c) linear system (changing state)
   :header-rows: 1

   * - setting
     - runs
     - after 5
     - after 10
     - after 15
     - after 20
     - distance AUC
     - wall s
   * - fixed K = 20
     - 4
     - 0.141
     - 0.102
     - 0.075
     - 0.053
     - 2.55
     - 54 + 2
   * - B = 5, greedy
     - 4
     - 0.105
     - 0.093
     - 0.082
     - 0.075
     - 4.12
     - 63 + 2
   * - B = 5, conditional
     - 3
     - 0.141
     - 0.119
     - 0.083
     - 0.077
     - 4.18
     - 516 + 1

.. list-table:: (c) pizza (changing state)
   :header-rows: 1

   * - setting
     - runs
     - after 5
     - after 10
     - after 15
     - after 20
     - distance AUC
     - wall s
   * - fixed K = 20
     - 4
     - 0.099
     - 0.046
     - 0.035
     - 0.020
     - 2.14
     - 52 + 6
   * - B = 5, greedy
     - 4
     - 0.173
     - 0.133
     - 0.116
     - 0.078
     - 4.84
     - 56 + 2
   * - B = 5, conditional
     - 3
     - 0.216
     - 0.148
     - 0.082
     - 0.063
     - 5.47
     - 530 + 1

