# Sample GitHub Actions workflow: run a scene on the GPU code path without a GPU (Mesa
# lavapipe, a Vulkan driver on the CPU) and fail the job when a diagnostic curve leaves its
# golden band. Copy to .github/workflows/ in your repository and edit the three variables.
#
# Make the golden once, on the same kind of runner (then the check reproduces it exactly
# and the bands only have to absorb real changes), and commit it:
#   powder simulate $SCENE -o run.mcap $SIMULATE_OPTIONS
#   powder golden run.mcap -o $GOLDEN
# After a change that is meant to move the result, make it again and review the diff.
name: powder golden curves

on:
  push:
  pull_request:

env:
  SCENE: scenes/my_avalanche.toml                       # your scene file
  SIMULATE_OPTIONS: --particles 3000 --until 0.05       # CI size: seconds, not hours
  GOLDEN: tests/golden/my_avalanche.json                # made by `powder golden`
  WGPU_BACKEND: vulkan          # without it wgpu may fall back to GL, which is not bit-exact
  XDG_RUNTIME_DIR: /tmp/xdg     # silences Mesa's warning
  SOURCE_DATE_EPOCH: "0"        # the log's one wall-clock field: byte-identical reruns

jobs:
  golden:
    runs-on: ubuntu-24.04
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4

      - name: Install Mesa lavapipe (Vulkan on the CPU)
        run: |
          sudo apt-get update -qq
          sudo apt-get install -y -qq mesa-vulkan-drivers libvulkan1
          mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"

      - name: Install powder
        # Or build it from a checkout: cargo build --release --locked
        run: cargo install --locked --git https://github.com/OWNER/powder powder

      - name: Run the scene on the GPU path
        run: powder simulate "$SCENE" -o run.mcap --backend gpu --quiet $SIMULATE_OPTIONS

      - name: Check the curves against the golden
        # exit 0: every curve inside its band; 1: a curve moved (the report says which, when
        # and by how much); 2: unusable input (another scene, a log shorter than the golden).
        run: powder check run.mcap --golden "$GOLDEN" --plot check.png

      - name: Keep the log and the picture of the check
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: powder-check
          path: |
            run.mcap
            check.png
