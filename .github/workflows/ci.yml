# hilrig's CI on GitHub's hosted runners: the README's test command, with vcan.
#
# GitHub's runner images carry no vcan module (actions/runner-images #13991), so the vcan
# group usually runs in a throw-away VM (tools/vm-run). The runners support nested
# virtualization: with the udev rule below the VM runs under KVM, at near-native speed;
# where KVM is missing or its guest hangs, tools/vm-run falls back to TCG, and says which
# it used in the log ("vm-run: guest under KVM: ..."). Where `modprobe vcan` works on the
# runner itself, the group runs on the host and no VM is booted.
name: ci

on:
  push:
  pull_request:

permissions:
  contents: read

# A newer push to the same branch or pull request cancels the run it makes stale.
concurrency:
  group: ci-${{ github.workflow }}-${{ github.ref }}
  cancel-in-progress: true

jobs:
  test:
    name: tests, vcan group and the paper scenario
    runs-on: ubuntu-latest
    timeout-minutes: 90
    permissions:
      contents: read
      checks: write # the JUnit report publishes a check run
    steps:
      - uses: actions/checkout@3d3c42e5aac5ba805825da76410c181273ba90b1 # v7.0.1
        with:
          persist-credentials: false

      - uses: actions/setup-python@5fda3b95a4ea91299a34e894583c3862153e4b97 # v7.0.0
        with:
          python-version: "3.11"

      - name: Let the runner user open /dev/kvm
        run: |
          echo 'KERNEL=="kvm", GROUP="kvm", MODE="0666", OPTIONS+="static_node=kvm"' \
            | sudo tee /etc/udev/rules.d/99-kvm4all.rules
          sudo udevadm control --reload-rules
          sudo udevadm trigger --name-match=kvm || true
          ls -l /dev/kvm || echo "no /dev/kvm on this runner: the VM will run under TCG"

      - name: vcan on the runner, where its kernel has the module
        continue-on-error: true
        run: |
          sudo apt-get update -q
          sudo apt-get install -y -q can-utils
          if sudo modprobe vcan; then
            sudo ip link add dev vcan0 type vcan
            sudo ip link set vcan0 up
            echo "vcan0 is up on the runner: the vcan group runs here"
          else
            echo "no vcan module on this runner: the vcan group runs through tools/vm-run"
          fi

      - name: Kernel release, for the cache key
        id: kernel
        run: echo "release=$(uname -r)" >> "$GITHUB_OUTPUT"

      - uses: actions/cache@27d5ce7f107fe9357f9df03efb73ab90386fccae # v5.0.5
        with:
          path: |
            .venv
            .cache/vm
          key: hilrig-${{ runner.os }}-${{ steps.kernel.outputs.release }}-${{ hashFiles('pyproject.toml') }}

      - name: Lint, type-check and the whole test suite (the README's test command)
        env:
          CI: "true"
          HILRIG_JUNIT_DIR: runs/junit
        run: .ci/run

      - name: The main job, a rig run of the paper scenario
        run: tools/rig --junit runs/junit/rig.xml

      - name: Upload the run directories
        if: always()
        uses: actions/upload-artifact@bbbca2ddaa5d8feaa63e36b76fdaad77386f024f # v7.0.0
        with:
          name: hilrig-runs
          path: runs/
          if-no-files-found: warn

      - name: Publish the JUnit results
        if: always()
        uses: mikepenz/action-junit-report@d9f48fc87bc235f7e214acf696ca5abc0a986f16 # v6.4.2
        with:
          report_paths: runs/junit/*.xml
