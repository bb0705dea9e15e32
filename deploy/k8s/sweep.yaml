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
# and scenes/ and robots/ into any small Linux image). Shards: completions (8) and the N of
# --shard auto/8 must agree; seeds: --seeds.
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
  backoffLimitPerIndex: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: tandem:latest
          workingDir: /tandem
          command: ["/bin/sh", "-c"]
          args:
            - >-
              tandem compare scenes/desktop_assembly.toml --seeds 100 --shard auto/8
              --csv /out/shard-$JOB_COMPLETION_INDEX.csv
          resources:
            requests:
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
        # Waits (at most two hours) until all eight shard files end with their `# end` line.
        - name: wait-for-shards
          image: tandem:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              for i in $(seq 1 720); do
              n=0; for f in /out/shard-*.csv; do tail -n 1 "$f" 2>/dev/null | grep -qx '# end' && n=$((n+1)); done;
              [ "$n" -ge 8 ] && exit 0; sleep 10; done; echo 'shards not complete after 2 h'; exit 1
          volumeMounts:
            - name: out
              mountPath: /out
      containers:
        - name: merge
          image: tandem:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              tandem merge /out/shard-*.csv --json > /out/result.json &&
              tandem merge /out/shard-*.csv
          volumeMounts:
            - name: out
              mountPath: /out
      volumes:
        - name: out
          persistentVolumeClaim:
            claimName: tandem-sweep
