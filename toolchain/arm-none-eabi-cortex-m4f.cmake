# Cortex-M4F (ARMv7E-M, single-precision FPU fpv4-sp-d16, hard-float ABI);
# images run under QEMU's MPS2 AN386 (Cortex-M4 with FPU).
set(BIPOSE_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(BIPOSE_QEMU_MACHINE mps2-an386)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-common.cmake)
