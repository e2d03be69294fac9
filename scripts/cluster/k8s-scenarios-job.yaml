# A scenario sweep as a Kubernetes Indexed Job: pod I of `completions` flies shard I/N into
# the shared volume (/data/shards/flights.shard-I-of-N.jsonl). CCDRL_SHARDS must equal
# `completions`: the index comes from JOB_COMPLETION_INDEX, the count from CCDRL_SHARDS.
# Then run k8s-scenarios-merge.yaml (see README.md):
#
#   kubectl apply -f scripts/cluster/k8s-scenarios-job.yaml
#   kubectl wait --for=condition=complete --timeout=2h job/ccdrl-scenarios
#   kubectl apply -f scripts/cluster/k8s-scenarios-merge.yaml
#
# The image must hold the `ccdrl` binary on its PATH and the repository's `config/` under
# /app (missions, policies, vehicle profiles); replace `image:` with yours.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: ccdrl-scenarios
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: ccdrl-scenarios
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 4
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: ghcr.io/example/ccdrl:latest
          workingDir: /app
          command: ["ccdrl", "scenarios", "run", "config/scenarios/robustness.toml",
                    "--shard", "auto", "--jobs", "2", "--out", "/data/shards"]
          env:
            - name: CCDRL_SHARDS
              value: "8"   # = completions
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: ccdrl-scenarios
