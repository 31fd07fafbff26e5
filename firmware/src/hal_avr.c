/* The HAL on an ATmega328P at 16 MHz.
 *
 * Pins: PD0/PD1 UART (115200 8N1), PD2 RS-485 driver enable (high = transmit),
 * PD3 STEP, PD4 DIR, PD5 driver ENABLE (active low), PD6 endstop (to ground, pulled up),
 * PB0 HX711 DOUT, PB1 HX711 SCK, PC0/ADC0 potentiometer wiper.
 * Timer1 interrupts at STEPPER_TICK_HZ for step generation and the millisecond clock.
 */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <util/delay.h>

#include "hal.h"
#include "node_config.h"
#include "stepper.h"

#define RX_SIZE 64u /* a power of two */
#define TICKS_PER_MS (STEPPER_TICK_HZ / 1000L)

static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;
static volatile uint32_t millis;
static uint8_t tick_div;
static uint8_t reset_flags __attribute__((section(".noinit")));
static int32_t hx711_last;
static uint16_t boot_count;
static uint16_t EEMEM boot_count_ee;

/* Runs before main: keep the reset cause and stop a watchdog left running by a reset. */
void hal_early_init(void) __attribute__((naked, used, section(".init3")));
void hal_early_init(void)
{
    reset_flags = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

void hal_init(void)
{
    /* Count this start in EEPROM (a few writes a day: far inside its 100,000 cycles). */
    boot_count = (uint16_t)(eeprom_read_word(&boot_count_ee) + 1u);
    eeprom_update_word(&boot_count_ee, boot_count);
    /* UART: double speed, UBRR = 16 gives 115200 baud within 2.1 %. */
    UCSR0A = (uint8_t)_BV(U2X0);
    UBRR0H = 0;
    UBRR0L = 16;
    UCSR0B = (uint8_t)(_BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0));
    UCSR0C = (uint8_t)(_BV(UCSZ01) | _BV(UCSZ00));

    DDRD |= (uint8_t)(_BV(PD2) | _BV(PD3) | _BV(PD4) | _BV(PD5));
    PORTD &= (uint8_t)~(_BV(PD2) | _BV(PD3) | _BV(PD4));
    PORTD |= (uint8_t)(_BV(PD5) | _BV(PD6)); /* driver off, endstop pull-up */
    DDRB |= (uint8_t)_BV(PB1);
    DDRB &= (uint8_t)~_BV(PB0);
    PORTB &= (uint8_t)~_BV(PB1);

    ADMUX = (uint8_t)_BV(REFS0); /* AVcc reference, ADC0 */
    ADCSRA = (uint8_t)(_BV(ADEN) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0));

    /* Timer1 CTC, prescaler 8: 16 MHz / 8 / 200 = 10 kHz. */
    TCCR1A = 0;
    TCCR1B = (uint8_t)(_BV(WGM12) | _BV(CS11));
    OCR1A = (uint16_t)(F_CPU / 8UL / STEPPER_TICK_HZ - 1UL);
    TIMSK1 = (uint8_t)_BV(OCIE1A);
}

ISR(USART_RX_vect)
{
    uint8_t b = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1u) & (RX_SIZE - 1u));
    if (next != rx_tail) {
        rx_buf[rx_head] = b;
        rx_head = next;
    }
}

ISR(TIMER1_COMPA_vect)
{
    if (++tick_div >= TICKS_PER_MS) {
        tick_div = 0;
        millis++;
    }
    node_timer_tick();
}

uint32_t hal_millis(void)
{
    uint32_t m;
    uint8_t s = SREG;
    cli();
    m = millis;
    SREG = s;
    return m;
}

int16_t hal_uart_read(void)
{
    uint8_t b;
    if (rx_head == rx_tail) {
        return -1;
    }
    b = rx_buf[rx_tail];
    rx_tail = (uint8_t)((rx_tail + 1u) & (RX_SIZE - 1u));
    return b;
}

void hal_uart_write(const uint8_t *data, uint8_t len)
{
    uint8_t i;
    PORTD |= (uint8_t)_BV(PD2);
    UCSR0A |= (uint8_t)_BV(TXC0); /* clear: set again when the last bit has left */
    for (i = 0; i < len; i++) {
        while (!(UCSR0A & _BV(UDRE0))) {
        }
        UDR0 = data[i];
    }
    while (!(UCSR0A & _BV(TXC0))) {
    }
    PORTD &= (uint8_t)~_BV(PD2); /* release the bus */
}

void hal_motor_enable(uint8_t on)
{
    if (on) {
        PORTD &= (uint8_t)~_BV(PD5);
    } else {
        PORTD |= (uint8_t)_BV(PD5);
    }
}

void hal_step(int8_t dir)
{
    if (dir > 0) {
        PORTD |= (uint8_t)_BV(PD4);
    } else {
        PORTD &= (uint8_t)~_BV(PD4);
    }
    _delay_us(1); /* DIR set-up time */
    PORTD |= (uint8_t)_BV(PD3);
    _delay_us(2); /* A4988/DRV8825 minimum pulse width */
    PORTD &= (uint8_t)~_BV(PD3);
}

uint8_t hal_endstop(void)
{
    return (PIND & _BV(PD6)) == 0;
}

static int32_t hx711_read(uint8_t *ok)
{
    uint32_t v = 0;
    uint8_t i, s;
    if (PINB & _BV(PB0)) {
        *ok = 0; /* conversion not ready (10 or 80 samples/s) */
        return hx711_last;
    }
    for (i = 0; i < 25u; i++) { /* 24 data bits, then one pulse: channel A, gain 128 */
        s = SREG;
        cli(); /* SCK high for more than 60 us would power the HX711 down */
        PORTB |= (uint8_t)_BV(PB1);
        _delay_us(1);
        if (i < 24u) {
            v = (v << 1) | ((PINB & _BV(PB0)) ? 1u : 0u);
        }
        PORTB &= (uint8_t)~_BV(PB1);
        SREG = s;
        _delay_us(1);
    }
    if (v & 0x800000UL) {
        v |= 0xFF000000UL; /* sign-extend the 24-bit two's complement value */
    }
    hx711_last = (int32_t)v;
    *ok = 1;
    return hx711_last;
}

static int32_t adc_read(void)
{
    ADCSRA |= (uint8_t)_BV(ADSC);
    while (ADCSRA & _BV(ADSC)) {
    }
    return (int32_t)ADC;
}

int32_t hal_sensor_raw(uint8_t kind, uint8_t *ok)
{
    if (kind == MPERL_KIND_LOAD_CELL) {
        return hx711_read(ok);
    }
    *ok = 1;
    return adc_read();
}

void hal_watchdog_start(void)
{
    wdt_enable(WDTO_250MS);
}

void hal_watchdog_kick(void)
{
    wdt_reset();
}

uint8_t hal_reset_was_watchdog(void)
{
    return (reset_flags & _BV(WDRF)) != 0;
}

uint16_t hal_boot_count(void)
{
    return boot_count;
}

uint8_t hal_irq_save(void)
{
    uint8_t s = SREG;
    cli();
    return s;
}

void hal_irq_restore(uint8_t state)
{
    SREG = state;
}
