# Builds the example control loop around the generated controller (besselnav export-c).
# `make run` runs it on this computer (a simulated robot); for a microcontroller, compile
# besselnav_ctrl.c with its toolchain, e.g.
#   arm-none-eabi-gcc -std=c99 -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os -c besselnav_ctrl.c
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -pedantic
LDLIBS = -lm

example: example_main.o besselnav_ctrl.o
	$(CC) $(CFLAGS) -o $@ example_main.o besselnav_ctrl.o $(LDLIBS)

example_main.o: example_main.c besselnav_ctrl.h
besselnav_ctrl.o: besselnav_ctrl.c besselnav_ctrl.h $(wildcard besselnav_schedule.h)

run: example
	./example

size: besselnav_ctrl.o
	size besselnav_ctrl.o

clean:
	rm -f example example_main.o besselnav_ctrl.o

.PHONY: run size clean
