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

# The circle is found by the detector; -v prints it next to the true one above.
demo: vulkan build
	@mkdir -p out
	$(DEFISH) -v correct assets/demo-fisheye.png -o out/demo-latlong.png --fov $(DEMO_FOV)
	$(DEFISH) detect assets/demo-fisheye.png --overlay out/demo-overlay.jpg
	@echo "wrote out/demo-latlong.png and out/demo-overlay.jpg (true circle: $(DEMO_CIRCLE))"

# The library alone must build without the command line's crates (clap, indicatif, plotters).
test: vulkan
	$(CARGO) check --lib --no-default-features
	$(CARGO) test

# Re-renders the pictures in assets/ that the README shows (the view path's frames need ffmpeg).
HARD_CIRCLE := 655.5,392,470
assets: vulkan build
	$(DEFISH) synth assets/demo-fisheye.png --canvas 1600x1200 --circle $(DEMO_CIRCLE) --fov $(DEMO_FOV)
	$(DEFISH) correct assets/demo-fisheye.png -o assets/demo-latlong.png \
		--circle $(DEMO_CIRCLE) --fov $(DEMO_FOV)
	$(DEFISH) detect assets/demo-fisheye.png --overlay assets/demo-overlay.jpg
	$(DEFISH) correct assets/demo-fisheye.png -o assets/demo-perspective.jpg --circle $(DEMO_CIRCLE) \
		--fov $(DEMO_FOV) --projection perspective --hfov 100 --yaw 35 --pitch -10 --size 800x600
	$(DEFISH) correct assets/demo-fisheye.png -o assets/demo-planet.jpg --circle $(DEMO_CIRCLE) \
		--fov $(DEMO_FOV) --projection stereographic --hfov 250 --pitch -90 --size 700x700
	$(DEFISH) correct assets/demo-fisheye.png -o assets/demo-small.png --circle $(DEMO_CIRCLE) \
		--fov $(DEMO_FOV) --projection perspective --hfov 120 --pitch -35 --size 240x180
	$(DEFISH) correct assets/demo-fisheye.png -o assets/demo-small-aa.png --circle $(DEMO_CIRCLE) \
		--fov $(DEMO_FOV) --projection perspective --hfov 120 --pitch -35 --size 240x180 --antialias
	$(DEFISH) synth assets/demo-dual.jpg --dual --canvas 1280x640 --fov 190 --back-rotation 3,-2,1
	$(DEFISH) correct --dual assets/demo-dual.jpg -o assets/demo-dual-sphere.jpg --back-rotation 3,-2,1
	$(DEFISH) correct --dual assets/demo-dual.jpg -o assets/demo-eac.jpg --back-rotation 3,-2,1 --projection eac --size 960x640
	ffmpeg -v error -y -i assets/demo-dual.jpg -filter_complex "[0]crop=640:640:0:0,transpose=2[f];[0]crop=640:640:640:0,transpose=1[b];[f][b]hstack" -q:v 3 assets/demo-theta.jpg
	$(DEFISH) correct --dual assets/demo-theta.jpg -o assets/demo-theta-sphere.jpg --dual-layout theta-s --back-rotation 3,-2,1
	$(DEFISH) correct --dual assets/demo-dual.jpg -o assets/demo-dual-unaligned.jpg
	ffmpeg -v error -y -i assets/demo-dual.jpg -vf crop=640:640:0:0 -q:v 2 assets/demo-pair-front.jpg
	ffmpeg -v error -y -i assets/demo-dual.jpg -vf crop=640:640:640:0 -q:v 2 assets/demo-pair-back.jpg
	$(DEFISH) correct --dual assets/demo-pair-front.jpg assets/demo-pair-back.jpg -o assets/demo-pair-sphere.jpg --align
	$(DEFISH) correct --dual assets/demo-dual.jpg -o assets/demo-dual-seam.jpg --back-rotation 3,-2,1 --projection perspective --yaw 90 --pitch -10 --hfov 40 --size 480x320
	$(DEFISH) correct --dual assets/demo-dual.jpg -o assets/demo-dual-seam-unaligned.jpg --projection perspective --yaw 90 --pitch -10 --hfov 40 --size 480x320
	$(DEFISH) synth assets/demo-dual-dim.jpg --dual --canvas 1280x640 --fov 190 --back-rotation 3,-2,1 --back-exposure 0.7,0.75,0.85
	$(DEFISH) correct --dual assets/demo-dual-dim.jpg -o assets/demo-dual-seam-exposure.jpg --back-rotation 3,-2,1 --projection perspective --yaw 90 --pitch -10 --hfov 40 --size 480x320
	$(DEFISH) correct --dual assets/demo-dual-dim.jpg -o assets/demo-dual-seam-matched.jpg --back-rotation 3,-2,1 --match-exposure --projection perspective --yaw 90 --pitch -10 --hfov 40 --size 480x320
	ffmpeg -v error -loop 1 -i assets/demo-fisheye.png -frames:v 31 -pix_fmt yuv444p -f yuv4mpegpipe - \
		| $(DEFISH) stream --format y4m --circle $(DEMO_CIRCLE) --fov $(DEMO_FOV) --projection perspective \
			--out-size 320x240 --view-path assets/demo-pan.csv \
		| ffmpeg -v error -y -f yuv4mpegpipe -i - -vf "select='not(mod(n\,10))',tile=4x1:padding=6:color=white" \
			-frames:v 1 -q:v 3 assets/demo-view-path.jpg
	$(DEFISH) synth assets/hard-fisheye.jpg --canvas 1280x800 --circle $(HARD_CIRCLE) --fov 190 \
		--dark-floor --vignette 0.6 --noise 6
	$(DEFISH) detect assets/hard-fisheye.jpg --overlay assets/hard-overlay.jpg
