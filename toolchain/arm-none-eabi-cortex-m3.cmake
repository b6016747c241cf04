# Cortex-M3 (ARMv7-M, NO floating-point unit, soft-float ABI): the float runtime
# runs on libgcc's single-precision soft-float helpers (__aeabi_f*), which is
# what docs/fixed-point.md measures the fixed-point runtime against. Images run under
# QEMU's MPS2 AN385 (Cortex-M3, no FPU).
set(BIPOSE_CPU_FLAGS "-mcpu=cortex-m3 -mthumb -mfloat-abi=soft")
set(BIPOSE_QEMU_MACHINE mps2-an385)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-common.cmake)
