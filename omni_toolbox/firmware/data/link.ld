/* link.ld: memory map of the PIL firmware; $flash_origin etc. are filled in by
 * omni_toolbox.firmware from the target's board (package data). */
ENTRY(pil_reset_handler)

MEMORY
{
  FLASH (rx) : ORIGIN = $flash_origin, LENGTH = $flash_length
  RAM (rwx) : ORIGIN = $ram_origin, LENGTH = $ram_length
}

SECTIONS
{
  .text :
  {
    KEEP(*(.vectors))
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  . = ALIGN(4);
  __data_load = .;
  .data : AT(__data_load)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM

  .bss (NOLOAD) :
  {
    __bss_start = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  __stack_top = ORIGIN(RAM) + LENGTH(RAM);
  /* Everything between __bss_end and __stack_top is stack (painted to measure it). */
  __stack_limit = __bss_end;
}
