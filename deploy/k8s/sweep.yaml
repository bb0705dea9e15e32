# A Tandem sweep on Kubernetes: an Indexed Job runs one shard of `tandem compare` per
# completion index (JOB_COMPLETION_INDEX -> --shard auto/N), writing to a shared volume; a
# second Job waits until every shard file is complete and merges them.
#
#   kubectl apply -f deploy/k8s/sweep.yaml
#   kubectl wait --for=condition=complete job/tandem-merge --timeout=2h
#   kubectl logs job/tandem-merge            # the table; result.json is on the volume
#
# The image must hold the tandem binary at /usr/local/bin/tandem and the scenes under
# /tandem/scenes (for example: build with `cargo build --release` and copy target/release/tandem
# and scenes/ and robots/ into any small Linux image). Shards: completions (8) and SHARDS must
# agree; seeds: --seeds.
#
# Each sweep writes under its own folder of the volume, /out/$SWEEP (SWEEP in both Jobs: give
# every sweep a new name, or delete the folder), so a re-used volume cannot mix sweeps. A shard
# that fails leaves shard-I.failed (its exit status and the end of its output); the merge then
# stops at once, naming it, instead of waiting. The results are written beside and moved into
# place only when the merge succeeded. Not run here on a cluster (the Slurm recipe is, see
# deploy/slurm/test.sh).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: tandem-sweep
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: tandem-sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  # A failed index stays failed (no retry), so that its marker means what it says.
  backoffLimitPerIndex: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: tandem:latest
          workingDir: /tandem
          env:
            - { name: SWEEP, value: "sweep-1" }
            - { name: SHARDS, value: "8" }
            # The shard's thread pool on the CPUs it asked for.
            - { name: RAYON_NUM_THREADS, value: "2" }
          command: ["/bin/sh", "-c"]
          args:
            - >-
              d="/out/$SWEEP"; mkdir -p "$d";
              i="$JOB_COMPLETION_INDEX";
              tandem compare scenes/desktop_assembly.toml --seeds 100 --shard "auto/$SHARDS"
              --csv "$d/shard-$i.csv" 2> "$d/shard-$i.log" ||
              { s=$?; { echo "exit status $s"; tail -n 5 "$d/shard-$i.log"; } > "$d/shard-$i.failed"; exit "$s"; }
          resources:
            requests:
              cpu: "2"
            limits:
              cpu: "2"
          volumeMounts:
            - name: out
              mountPath: /out
      volumes:
        - name: out
          persistentVolumeClaim:
            claimName: tandem-sweep
---
apiVersion: batch/v1
kind: Job
metadata:
  name: tandem-merge
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      initContainers:
        # Waits (at most two hours) until all shards end with their `# end` line; stops at once
        # when one failed, naming it.
        - name: wait-for-shards
          image: tandem:latest
          env:
            - { name: SWEEP, value: "sweep-1" }
            - { name: SHARDS, value: "8" }
          command: ["/bin/sh", "-c"]
          args:
            - >-
              d="/out/$SWEEP";
              for t in $(seq 1 720); do
              for f in "$d"/shard-*.failed; do [ -e "$f" ] && { echo "failed: $f"; cat "$f"; exit 1; }; done;
              n=0; i=0; while [ "$i" -lt "$SHARDS" ]; do
              tail -n 1 "$d/shard-$i.csv" 2>/dev/null | grep -qx '# end' && n=$((n+1)); i=$((i+1)); done;
              [ "$n" -ge "$SHARDS" ] && exit 0; sleep 10; done;
              echo "shards of $SWEEP not complete after 2 h"; exit 1
          volumeMounts:
            - name: out
              mountPath: /out
      containers:
        - name: merge
          image: tandem:latest
          env:
            - { name: SWEEP, value: "sweep-1" }
          command: ["/bin/sh", "-c"]
          args:
            - >-
              d="/out/$SWEEP";
              tandem merge "$d"/shard-*.csv --json > "$d/result.json.tmp" &&
              tandem merge "$d"/shard-*.csv > "$d/result.txt.tmp" &&
              mv "$d/result.json.tmp" "$d/result.json" && mv "$d/result.txt.tmp" "$d/result.txt" &&
              cat "$d/result.txt"
          volumeMounts:
            - name: out
              mountPath: /out
      volumes:
        - name: out
          persistentVolumeClaim:
            claimName: tandem-sweep
