# The two commands of the README: `make demo` corrects the demo picture, `make test` runs the
# tests. Both first make sure a Vulkan driver is present (lavapipe works without a GPU).

CARGO ?= cargo
DEFISH := target/release/defish

# The demo picture's true circle and lens, as rendered by `make assets` (see assets/README.md).
DEMO_CIRCLE := 820.5,610,575
DEMO_FOV := 190

.PHONY: demo test vulkan build assets

vulkan:
	@./.ci/ensure-vulkan

build:
	$(CARGO) build --release

demo: vulkan build
	@mkdir -p out
	$(DEFISH) -v correct assets/demo-fisheye.png -o out/demo-latlong.png \
		--circle $(DEMO_CIRCLE) --fov $(DEMO_FOV)
	@echo "wrote out/demo-latlong.png"

test: vulkan
	$(CARGO) test

# Re-renders the demo input and the corrected picture the README shows.
assets: vulkan build
	$(DEFISH) synth assets/demo-fisheye.png --canvas 1600x1200 --circle $(DEMO_CIRCLE) --fov $(DEMO_FOV)
	$(DEFISH) correct assets/demo-fisheye.png -o assets/demo-latlong.png \
		--circle $(DEMO_CIRCLE) --fov $(DEMO_FOV)
